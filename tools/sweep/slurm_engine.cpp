#include "tools/sweep/slurm_engine.h"

#include <sys/stat.h>

#include <filesystem>

#include "core/errors.h"
#include "tools/sweep/process.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::sweep {

namespace {

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string trimJobId(const std::string& out) {
  std::string id = out.substr(0, out.find_first_of(";\n\r "));
  return id;
}

std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

void writeScript(const std::string& path, const std::string& text) {
  writeTextAtomic(path, text);
  chmod(path.c_str(), 0755);
}

std::string taskScript(const SweepDir& d, const SlurmSubmit& o) {
  std::string cmd = shellQuote(o.exe) + " --quiet";
  for (const auto& a : o.globalArgs) {
    cmd += ' ';  // piece by piece: GCC 12 -Wrestrict on " " + string (PR 105329)
    cmd += shellQuote(a);
  }
  const std::string logs = shellQuote((fs::path(d.root) / "logs").string());
  return "#!/bin/bash\n"
         "# One variant of the sweep in " +
         d.root +
         " per array element (voxcam sweep).\n"
         "k=$SLURM_ARRAY_TASK_ID\n"
         "export VOXCAM_SWEEP_ENGINE=slurm\n"
         "export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}\n"
         "# The job's memory as voxcam's budget: work that would not fit is refused, not killed.\n"
         "mem=()\n"
         "if [ -n \"${SLURM_MEM_PER_NODE:-}\" ]; then\n"
         "  mem=(--max-memory \"$((SLURM_MEM_PER_NODE * 9 / 10))M\")\n"
         "fi\n"
         "# scancel and time limits send SIGTERM: pass it on, wait for voxcam to remove its\n"
         "# temporary folder, and record how the task ended.\n"
         "sig=\n"
         "trap 'sig=15; kill -TERM \"$child\" 2>/dev/null' TERM\n" +
         cmd + " \"${mem[@]}\" sweep task " + shellQuote(d.root) + " \"$k\" &\n" +
         "child=$!\n"
         "wait \"$child\"\n"
         "rc=$?\n"
         "while kill -0 \"$child\" 2>/dev/null; do\n"
         "  wait \"$child\"\n"
         "  rc=$?\n"
         "done\n"
         "status=$rc\n"
         "if [ -n \"$sig\" ]; then status=\"signal $sig\"; fi\n"
         "echo \"$status\" >" +
         logs + "/\"$k\".exit.tmp && mv -f " + logs + "/\"$k\".exit.tmp " + logs +
         "/\"$k\".exit\n"
         "exit \"$rc\"\n";
}

std::string collectScript(const SweepDir& d, const SlurmSubmit& o) {
  // Exit 1 (no best yet, or variants missing) still wrote every output: the job did its work.
  return "#!/bin/bash\n# Collects the sweep in " + d.root + " (voxcam sweep).\n" +
         shellQuote(o.exe) + " sweep collect " + shellQuote(d.root) + "\nrc=$?\n" +
         "if [ \"$rc\" -eq 1 ]; then exit 0; fi\nexit \"$rc\"\n";
}

void common(std::vector<std::string>& a, const Sweep& s) {
  if (!s.slurm.partition.empty()) a.push_back("--partition=" + s.slurm.partition);
  if (!s.slurm.account.empty()) a.push_back("--account=" + s.slurm.account);
}

}  // namespace

std::string arraySpec(const std::vector<size_t>& v, int maxParallel) {
  std::string out;
  for (size_t i = 0; i < v.size();) {
    size_t j = i;
    while (j + 1 < v.size() && v[j + 1] == v[j] + 1) ++j;
    // Piece by piece: GCC 12 misfires -Wrestrict on `"," + std::string&&` (PR 105329).
    if (!out.empty()) out += ',';
    out += std::to_string(v[i]);
    if (j > i) {
      out += '-';
      out += std::to_string(v[j]);
    }
    i = j + 1;
  }
  if (maxParallel > 0) {
    out += '%';
    out += std::to_string(maxParallel);
  }
  return out;
}

std::vector<std::string> splitWords(const std::string& text) {
  std::vector<std::string> words;
  std::string cur;
  bool inWord = false;
  char quote = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quote) {
      if (c == quote) {
        quote = 0;
      } else if (c == '\\' && quote == '"' && i + 1 < text.size()) {
        cur += text[++i];
      } else {
        cur += c;
      }
    } else if (c == '\'' || c == '"') {
      quote = c;
      inWord = true;
    } else if (c == '\\' && i + 1 < text.size()) {
      cur += text[++i];
      inWord = true;
    } else if (c == ' ' || c == '\t' || c == '\n') {
      if (inWord) words.push_back(cur);
      cur.clear();
      inWord = false;
    } else {
      cur += c;
      inWord = true;
    }
  }
  if (quote) throw UsageError("unclosed quote in the Slurm options", "--slurm-opt");
  if (inWord) words.push_back(cur);
  return words;
}

std::vector<std::string> arrayArgs(const Sweep& s, const SweepDir& d, const std::string& spec,
                                   const std::vector<std::string>& extra) {
  const std::string logs = (fs::path(d.root) / "logs").string();
  std::vector<std::string> a = {"--parsable",
                                "--job-name=voxcam-sweep-" + s.name,
                                "--array=" + spec,
                                "--chdir=" + d.root,
                                "--output=" + logs + "/%a.out",
                                "--error=" + logs + "/%a.err",
                                "--cpus-per-task=" + std::to_string(s.slurm.cpusPerTask)};
  common(a, s);
  if (!s.slurm.time.empty()) a.push_back("--time=" + s.slurm.time);
  if (!s.slurm.mem.empty()) a.push_back("--mem=" + s.slurm.mem);
  if (!s.slurm.gres.empty()) a.push_back("--gres=" + s.slurm.gres);
  a.insert(a.end(), extra.begin(), extra.end());
  a.push_back((fs::path(d.root) / "slurm" / "task.sh").string());
  return a;
}

std::vector<std::string> collectArgs(const Sweep& s, const SweepDir& d,
                                     const std::string& arrayJob) {
  const std::string logs = (fs::path(d.root) / "logs").string();
  std::vector<std::string> a = {"--parsable",
                                "--job-name=voxcam-sweep-collect-" + s.name,
                                "--dependency=afterany:" + arrayJob,
                                "--chdir=" + d.root,
                                "--output=" + logs + "/collect.out",
                                "--error=" + logs + "/collect.err",
                                "--ntasks=1",
                                "--cpus-per-task=1"};
  common(a, s);
  a.push_back((fs::path(d.root) / "slurm" / "collect.sh").string());
  return a;
}

Submission submitSlurm(const Sweep& s, const SweepDir& d, const std::vector<size_t>& variants,
                       const SlurmSubmit& o) {
  if (!onPath("sbatch"))
    throw UsageError(
        "sbatch is not on PATH (--engine slurm needs Slurm's client tools; "
        "tools/slurm-local start runs a one-node cluster here)",
        "--engine slurm");
  fs::create_directories(fs::path(d.root) / "slurm");
  writeScript((fs::path(d.root) / "slurm" / "task.sh").string(), taskScript(d, o));
  writeScript((fs::path(d.root) / "slurm" / "collect.sh").string(), collectScript(d, o));
  Submission sub;
  sub.variants = variants;
  std::vector<std::string> argv = {"sbatch"};
  const auto aa = arrayArgs(s, d, arraySpec(variants, s.slurm.maxParallel), o.extra);
  argv.insert(argv.end(), aa.begin(), aa.end());
  ProcessResult r = runProcess(argv);
  sub.arrayJob = trimJobId(r.out);
  if (r.code != 0 || sub.arrayJob.empty())
    throw UsageError("sbatch refused the array: " + oneLine(r.err.empty() ? r.out : r.err),
                     "--engine slurm");
  argv = {"sbatch"};
  const auto ca = collectArgs(s, d, sub.arrayJob);
  argv.insert(argv.end(), ca.begin(), ca.end());
  r = runProcess(argv);
  sub.collectJob = trimJobId(r.out);
  if (r.code != 0 || sub.collectJob.empty()) {
    (void)runProcess({"scancel", sub.arrayJob});
    throw UsageError("sbatch refused the collect job (the array was cancelled): " +
                         oneLine(r.err.empty() ? r.out : r.err),
                     "--engine slurm");
  }
  recordEngine(d, "slurm", &sub);
  return sub;
}

json readEngineFile(const SweepDir& d) {
  const std::string text = readText(d.file("engine.json"));
  if (text.empty()) return {{"engine", nullptr}, {"submissions", json::array()}};
  try {
    return json::parse(text);
  } catch (const json::exception&) {
    throw InputError("damaged engine.json", SourceLocation{d.file("engine.json")});
  }
}

void recordEngine(const SweepDir& d, const std::string& engine, const Submission* sub) {
  json j = readEngineFile(d);
  j["engine"] = engine;
  if (sub)
    j["submissions"].push_back({{"array_job", sub->arrayJob},
                                {"collect_job", sub->collectJob},
                                {"variants", sub->variants},
                                {"array", arraySpec(sub->variants, 0)}});
  writeTextAtomic(d.file("engine.json"), j.dump(1) + "\n");
}

}  // namespace voxcam::sweep
