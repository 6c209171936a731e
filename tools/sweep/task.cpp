#include "tools/sweep/task.h"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>

#include "core/errors.h"
#include "tools/sweep/sweep_dir.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::sweep {

namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Paths the runner wrote while the folder had its temporary name, made final.
void renamePaths(json& j, const std::string& from, const std::string& to) {
  if (j.is_string()) {
    std::string s = j.get<std::string>();
    if (s.rfind(from, 0) == 0) j = to + s.substr(from.size());
  } else if (j.is_structured()) {
    for (auto& v : j) renamePaths(v, from, to);
  }
}

}  // namespace

void runTask(const std::string& dir, long long k, const VariantRunner& run) {
  const Sweep s = openSweepDir(dir);
  if (k < 0 || size_t(k) >= s.variants.size())
    throw UsageError("variant " + std::to_string(k) + " is not in this sweep (it has " +
                         std::to_string(s.variants.size()) + ": 0.." +
                         std::to_string(s.variants.size() - 1) + ")",
                     dir);
  const SweepDir d{fs::absolute(dir).lexically_normal().string()};
  const scene::Scene sc = buildVariant(s, size_t(k));
  const std::string host = hostName();
  const std::string tmp =
      (fs::path(d.root) / "variants" /
       ("." + std::to_string(k) + ".tmp-" + host + "-" + std::to_string(getpid())))
          .string();
  const std::string final = d.variant(size_t(k));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string started = utcNow();
  try {
    const bool render = s.render ? *s.render : sc.render;
    TaskOutput out = run(sc, tmp, render);
    const double workS =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fs::path program(out.program);
    if (!program.empty() && program.parent_path() != fs::path(tmp)) {
      fs::copy_file(program, fs::path(tmp) / program.filename(),
                    fs::copy_options::overwrite_existing);
    }
    json metrics = out.metrics;
    renamePaths(metrics, tmp, final);
    writeTextAtomic((fs::path(tmp) / "metrics.json").string(), metrics.dump(1) + "\n");
    json params = json::object();
    for (const auto& [key, value] : s.variants[size_t(k)].params) params[key] = value;
    std::string engine = env("VOXCAM_SWEEP_ENGINE");
    if (engine.empty()) engine = env("SLURM_ARRAY_TASK_ID").empty() ? "local" : "slurm";
    const json task = {
        {"variant", k},
        {"params", params},
        {"engine", engine},
        {"host", host},
        {"pid", getpid()},
        {"started", started},
        {"work_s", workS},
        {"program", program.filename().string()},
        {"report", out.report.empty() ? "" : fs::path(out.report).filename().string()},
        {"cuda_visible_devices", env("CUDA_VISIBLE_DEVICES")},
        {"omp_num_threads", env("OMP_NUM_THREADS")},
        {"slurm_job_id", env("SLURM_JOB_ID")},
        {"slurm_array_job_id", env("SLURM_ARRAY_JOB_ID")},
        {"slurm_array_task_id", env("SLURM_ARRAY_TASK_ID")}};
    writeTextAtomic((fs::path(tmp) / "task.json").string(), task.dump(1) + "\n");
    // A rerun of a finished variant replaces it.
    fs::remove_all(final, ec);
    fs::rename(tmp, final, ec);
    if (ec) throw InputError("cannot rename the variant folder: " + ec.message(), final);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace voxcam::sweep
