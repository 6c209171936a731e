#include "tools/sweep/sweep_status.h"

#include <signal.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "tools/sweep/slurm_engine.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::sweep {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A local task at work on variant k: its temporary folder, named for this host and a live pid.
bool runningHere(const SweepDir& d, size_t k) {
  const std::string prefix = "." + std::to_string(k) + ".tmp-" + hostName() + "-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(d.root) / "variants", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid = n.substr(prefix.size());
    if (!pid.empty() && pid.find_first_not_of("0123456789") == std::string::npos &&
        kill(std::stoi(pid), 0) == 0)
      return true;
  }
  return false;
}

}  // namespace

SweepStatus sweepStatus(const SweepDir& d, const Sweep& s) {
  SweepStatus st;
  const json engine = readEngineFile(d);
  st.engine = engine["engine"].is_string() ? engine["engine"].get<std::string>() : "";
  // The latest submission of each variant, and what the queue says of it.
  std::map<size_t, std::string> jobOf;
  std::vector<std::string> ids;
  for (const auto& sub : engine["submissions"]) {
    const std::string a = sub.value("array_job", ""), c = sub.value("collect_job", "");
    for (const auto& k : sub["variants"]) jobOf[k.get<size_t>()] = a;
    if (!a.empty()) ids.push_back(a);
    if (!c.empty()) ids.push_back(c);
  }
  std::map<std::pair<std::string, long>, QueueEntry> queue;
  if (!ids.empty()) {
    for (const auto& e : queryJobs(ids)) {
      queue[{e.job, e.arrayTask}] = e;
      if (activeState(e.state) &&
          std::find(st.activeJobs.begin(), st.activeJobs.end(), e.job) == st.activeJobs.end())
        st.activeJobs.push_back(e.job);
    }
    for (const auto& sub : engine["submissions"]) {
      const std::string c = sub.value("collect_job", "");
      const auto it = queue.find({c, -1});
      st.jobs.push_back({{"array_job", sub.value("array_job", "")},
                         {"collect_job", c},
                         {"collect_state", it == queue.end() ? "" : it->second.state}});
    }
  }
  for (size_t k = 0; k < s.variants.size(); ++k) {
    VariantStatus v;
    v.variant = k;
    const VariantFiles f = scanVariant(d, k);
    if (f.state == VariantFiles::Done) {
      const json m =
          json::parse(readText((fs::path(d.variant(k)) / "metrics.json").string()), nullptr, false);
      v.state = m.is_object() && m.value("verdict", "") == "pass" ? "pass" : "fail";
    } else {
      const auto job = jobOf.find(k);
      const QueueEntry* q = nullptr;
      if (job != jobOf.end()) {
        const auto it = queue.find({job->second, long(k)});
        if (it != queue.end()) q = &it->second;
      }
      if (q && activeState(q->state)) {
        v.state = q->state == "PENDING" ? "pending" : "running";
        v.detail = "slurm " + job->second + "_" + std::to_string(k) + " " + q->state +
                   (q->reason.empty() || q->reason == "None" ? "" : " (" + q->reason + ")");
      } else if (!q && st.engine != "slurm" && runningHere(d, k)) {
        v.state = "running";
      } else {
        v.state = f.state == VariantFiles::Failed ? "failed" : "missing";
        v.detail = q ? "slurm " + lower(q->state) : "";
        if (!f.reason.empty()) v.detail += (v.detail.empty() ? "" : ": ") + f.reason;
      }
    }
    ++st.counts[v.state];
    st.variants.push_back(v);
  }
  return st;
}

json statusJson(const SweepStatus& st) {
  json vs = json::array();
  for (const auto& v : st.variants)
    vs.push_back({{"variant", v.variant}, {"state", v.state}, {"detail", v.detail}});
  return {{"engine", st.engine},
          {"counts", st.counts},
          {"active_jobs", st.activeJobs},
          {"jobs", st.jobs},
          {"variants", vs}};
}

std::string statusText(const SweepStatus& st, const Sweep& s) {
  auto n = [&](const char* k) {
    const auto it = st.counts.find(k);
    return std::to_string(it == st.counts.end() ? 0 : it->second);
  };
  std::string out = "sweep " + s.name + ": " + std::to_string(st.variants.size()) +
                    " variants: " + n("pass") + " pass, " + n("fail") + " fail, " + n("running") +
                    " running, " + n("pending") + " pending, " + n("failed") + " failed, " +
                    n("missing") + " missing" +
                    (st.engine.empty() ? "" : " (engine " + st.engine + ")") + "\n";
  for (const auto& j : st.jobs)
    out += "  slurm array job " + j.value("array_job", "") + ", collect job " +
           j.value("collect_job", "") +
           (j.value("collect_state", "").empty() ? "" : " " + j.value("collect_state", "")) + "\n";
  for (const auto& v : st.variants)
    if (v.state != "pass" && v.state != "fail")
      out += "  variant " + std::to_string(v.variant) + ": " + v.state +
             (v.detail.empty() ? "" : " — " + v.detail) + "\n";
  return out;
}

std::vector<size_t> variantsToResume(const SweepStatus& st) {
  std::vector<size_t> out;
  for (const auto& v : st.variants)
    if (v.state == "failed" || v.state == "missing") out.push_back(v.variant);
  return out;
}

}  // namespace voxcam::sweep
