#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/errors.h"
#include "tools/sweep/collect.h"
#include "tools/sweep/scene_path.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::sweep {

namespace {

double timing(const json& m, const char* key) {
  const json* t = findAtPath(m, std::string("timing_s.") + key);
  return t && t->is_number() ? t->get<double>() : -1;
}

std::string csvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A value as a table cell: strings bare, numbers in JSON's shortest round-trip form.
std::string cellOf(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string paramCell(const ResultRow& row, const Sweep& s, const std::string& key) {
  for (const auto& [k, v] : s.variants[row.variant].params)
    if (k == key) return cellOf(v);
  return "";
}

// Paths inside the sweep folder as relative ones: the table must not depend on where DIR is.
void relativize(json& j, const std::string& prefix) {
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    if (s.rfind(prefix, 0) == 0) j = s.substr(prefix.size());
  } else if (j.is_structured()) {
    for (auto& v : j) relativize(v, prefix);
  }
}

}  // namespace

const std::vector<std::string>& runDependentColumns() {
  static const std::vector<std::string> cols = {"plan_s", "simulate_s", "wall_s", "engine", "host"};
  return cols;
}

void flattenMetrics(const json& m, const std::string& prefix,
                    std::vector<std::pair<std::string, json>>& out) {
  for (auto it = m.begin(); it != m.end(); ++it) {
    const std::string name = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (prefix.empty() && (it.key() == "timing_s" || it.key() == "scene" || it.key() == "verdict"))
      continue;
    if (it->is_object())
      flattenMetrics(*it, name, out);
    else if (!it->is_array() && !it->is_null())
      out.emplace_back(name, *it);
  }
}

Results gatherResults(const SweepDir& d, const Sweep& s) {
  Results r;
  r.keys = s.keys;
  std::set<std::string> metricNames;
  for (size_t k = 0; k < s.variants.size(); ++k) {
    ResultRow row;
    row.variant = k;
    const VariantFiles f = scanVariant(d, k);
    if (f.state == VariantFiles::Done) {
      try {
        row.metrics = json::parse(readText((fs::path(d.variant(k)) / "metrics.json").string()));
        relativize(row.metrics, d.root + "/");
        const std::string task = readText((fs::path(d.variant(k)) / "task.json").string());
        if (!task.empty()) row.task = json::parse(task);
        row.status = row.metrics.value("verdict", "") == "pass" ? "pass" : "fail";
      } catch (const json::exception& e) {
        row.status = "failed";
        row.reason = std::string("unreadable results: ") + e.what();
        row.metrics = json::object();
      }
    } else {
      row.status = f.state == VariantFiles::Failed ? "failed" : "missing";
      row.reason = f.reason;
    }
    if (row.status == "pass") ++r.pass;
    if (row.status == "fail") ++r.fail;
    if (row.status == "failed") r.failed.push_back(k);
    if (row.status == "missing") r.missing.push_back(k);
    std::vector<std::pair<std::string, json>> flat;
    flattenMetrics(row.metrics, "", flat);
    for (const auto& [name, v] : flat) metricNames.insert(name);
    r.rows.push_back(std::move(row));
  }
  r.metrics.assign(metricNames.begin(), metricNames.end());
  return r;
}

std::string resultsCsv(const Results& r, const Sweep& s) {
  std::string out = "variant,status";
  for (const auto& k : r.keys) out += "," + csvCell(k);
  out += ",verdict";
  for (const auto& m : r.metrics) out += "," + csvCell(m);
  for (const auto& c : runDependentColumns()) out += "," + c;
  out += ",program,report,reason\n";
  for (const auto& row : r.rows) {
    std::map<std::string, json> flat;
    {
      std::vector<std::pair<std::string, json>> v;
      flattenMetrics(row.metrics, "", v);
      flat.insert(v.begin(), v.end());
    }
    // Piece by piece: GCC 12 misfires -Wrestrict on `"," + std::string&&` (PR 105329).
    out += std::to_string(row.variant);
    out += ',';
    out += row.status;
    for (const auto& k : r.keys) {
      out += ',';
      out += csvCell(paramCell(row, s, k));
    }
    out += ',';
    out += cellOf(row.metrics.value("verdict", json()));
    for (const auto& m : r.metrics) {
      const auto it = flat.find(m);
      out += ',';
      out += csvCell(it == flat.end() ? "" : cellOf(it->second));
    }
    const double plan = timing(row.metrics, "plan"), sim = timing(row.metrics, "simulate");
    out += "," + (plan >= 0 ? json(plan).dump() : "");
    out += "," + (sim >= 0 ? json(sim).dump() : "");
    out += "," + cellOf(row.task.value("work_s", json()));
    out += "," + csvCell(cellOf(row.task.value("engine", json())));
    out += "," + csvCell(cellOf(row.task.value("host", json())));
    const std::string prog = row.task.value("program", "");
    const std::string rep = row.task.value("report", "");
    const std::string base = "variants/" + std::to_string(row.variant) + "/";
    out += "," + csvCell(prog.empty() ? "" : base + prog);
    out += "," + csvCell(rep.empty() ? "" : base + rep);
    out += "," + csvCell(row.reason) + "\n";
  }
  return out;
}

json resultsJson(const Results& r, const Sweep& s) {
  json rows = json::array();
  for (const auto& row : r.rows) {
    json params = json::object();
    for (const auto& [k, v] : s.variants[row.variant].params) params[k] = v;
    json metrics = json::object();
    std::vector<std::pair<std::string, json>> flat;
    flattenMetrics(row.metrics, "", flat);
    for (const auto& [name, v] : flat) metrics[name] = v;
    const double plan = timing(row.metrics, "plan"), sim = timing(row.metrics, "simulate");
    const std::string base = "variants/" + std::to_string(row.variant) + "/";
    const std::string prog = row.task.value("program", "");
    const std::string rep = row.task.value("report", "");
    rows.push_back({{"variant", row.variant},
                    {"status", row.status},
                    {"params", params},
                    {"verdict", row.metrics.value("verdict", json())},
                    {"metrics", metrics},
                    {"plan_s", plan >= 0 ? json(plan) : json()},
                    {"simulate_s", sim >= 0 ? json(sim) : json()},
                    {"wall_s", row.task.value("work_s", json())},
                    {"engine", row.task.value("engine", json())},
                    {"host", row.task.value("host", json())},
                    {"program", prog.empty() ? json() : json(base + prog)},
                    {"report", rep.empty() ? json() : json(base + rep)},
                    {"reason", row.reason}});
  }
  json best = r.best ? json(r.rows[*r.best].variant) : json();
  return {{"sweep", s.name},
          {"keys", r.keys},
          {"objective",
           {{"metric", s.objective.metric}, {"goal", s.objective.minimize ? "min" : "max"}}},
          {"counts",
           {{"variants", r.rows.size()},
            {"pass", r.pass},
            {"fail", r.fail},
            {"failed", r.failed.size()},
            {"missing", r.missing.size()}}},
          {"best", best},
          {"why", r.why},
          {"rows", rows}};
}

}  // namespace voxcam::sweep
