// The winner of a sweep and collect's outputs.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "tools/sweep/collect.h"
#include "tools/sweep/scene_path.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::sweep {

namespace {

std::optional<double> objectiveOf(const ResultRow& row, const Objective& o) {
  const json* v = findAtPath(row.metrics, o.metric);
  if (!v || !v->is_number()) return std::nullopt;
  const double x = v->get<double>();
  if (!std::isfinite(x)) return std::nullopt;
  return x;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string counts(const Results& r) {
  return std::to_string(r.fail) + " failed acceptance, " + std::to_string(r.failed.size()) +
         " failed to run, " + std::to_string(r.missing.size()) + " missing";
}

}  // namespace

void chooseBest(Results& r, const Sweep& s) {
  const Objective& o = s.objective;
  std::optional<size_t> best, second;
  std::optional<double> bestV, secondV;
  size_t eligible = 0;
  for (size_t i = 0; i < r.rows.size(); ++i) {
    if (r.rows[i].status != "pass") continue;
    const auto v = objectiveOf(r.rows[i], o);
    if (!v) continue;
    ++eligible;
    const bool better = !bestV || (o.minimize ? *v < *bestV : *v > *bestV);
    if (better) {
      second = best;
      secondV = bestV;
      best = i;
      bestV = v;
    } else if (!secondV || (o.minimize ? *v < *secondV : *v > *secondV)) {
      second = i;
      secondV = v;
    }
  }
  r.best = best;
  const std::string word = o.minimize ? "lowest " : "highest ";
  if (!best) {
    r.why = r.pass == 0 ? "no variant passed the acceptance spec (" + counts(r) + ")"
                        : "no passing variant has the objective " + o.metric + " in its metrics";
    return;
  }
  const ResultRow& b = r.rows[*best];
  r.why = "variant " + std::to_string(b.variant) + " (" + describeParams(s.variants[b.variant]) +
          "): " + word + o.metric + " " + num(*bestV) + " of the " + std::to_string(eligible) +
          " variants that pass the acceptance spec";
  if (second) {
    const double rel = *secondV != 0 ? (*secondV - *bestV) / std::abs(*secondV) * 100 : 0;
    r.why += "; runner-up variant " + std::to_string(r.rows[*second].variant) + " at " +
             num(*secondV) + " (" + num(std::abs(rel)) + " % " + (o.minimize ? "more" : "less") +
             ")";
  }
  r.why += "; " + counts(r);
}

Results collectSweep(const std::string& dir) {
  const Sweep s = openSweepDir(dir);
  const SweepDir d{fs::absolute(dir).lexically_normal().string()};
  Results r = gatherResults(d, s);
  chooseBest(r, s);
  writeTextAtomic(d.file("results.csv"), resultsCsv(r, s));
  writeTextAtomic(d.file("results.json"), resultsJson(r, s).dump(1) + "\n");
  json best = {{"variant", nullptr}, {"why", r.why}};
  std::error_code ec;
  if (r.best) {
    const ResultRow& b = r.rows[*r.best];
    json params = json::object();
    for (const auto& [k, v] : s.variants[b.variant].params) params[k] = v;
    const std::string base = "variants/" + std::to_string(b.variant) + "/";
    const std::string prog = b.task.value("program", "");
    const std::string rep = b.task.value("report", "");
    best = {{"variant", b.variant},
            {"params", params},
            {"objective",
             {{"metric", s.objective.metric},
              {"goal", s.objective.minimize ? "min" : "max"},
              {"value", *findAtPath(b.metrics, s.objective.metric)}}},
            {"verdict", "pass"},
            {"why", r.why},
            {"program", prog.empty() ? json() : json(base + prog)},
            {"report", rep.empty() ? json() : json(base + rep)},
            {"metrics", b.metrics}};
    if (!prog.empty())
      writeTextAtomic(d.file("best.ngc"),
                      readText((fs::path(d.variant(b.variant)) / prog).string()));
  } else {
    fs::remove(d.file("best.ngc"), ec);
  }
  writeTextAtomic(d.file("best.json"), best.dump(1) + "\n");
  writeTextAtomic(d.file("report.html"), reportHtml(r, s));
  return r;
}

}  // namespace voxcam::sweep
