#pragma once
// `voxcam sweep collect DIR`: gathers every variant's files into one table, picks the best
// program and writes results.csv, results.json, best.json, best.ngc and report.html (all through
// temporaries and renames). Reads only files, so it works the same after either engine.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tools/sweep/sweep_dir.h"
#include "tools/sweep/sweep_spec.h"

namespace voxcam::sweep {

struct ResultRow {
  size_t variant = 0;
  std::string status;  // "pass" | "fail" (finished; the verdict) | "failed" | "missing"
  std::string reason;  // failed / missing: why, as far as the files say
  nlohmann::json metrics = nlohmann::json::object();  // metrics.json ({} when not finished)
  nlohmann::json task = nlohmann::json::object();     // task.json
};

struct Results {
  std::vector<std::string> keys;     // the varied keys (columns after "status")
  std::vector<std::string> metrics;  // flattened metric columns, sorted
  std::vector<ResultRow> rows;
  std::optional<size_t> best;  // index into rows
  std::string why;             // why best is best, or why there is none
  size_t pass = 0, fail = 0;
  std::vector<size_t> failed, missing;  // variant numbers
};

// Columns whose values depend on where and when a variant ran, not on what it is: the same
// sweep on two engines differs only in these.
const std::vector<std::string>& runDependentColumns();

// Reads every variant's files (nothing is written).
Results gatherResults(const SweepDir& d, const Sweep& s);
// The best finished, passing variant by the objective (ties: the lower variant number); sets
// r.best and r.why.
void chooseBest(Results& r, const Sweep& s);
// The table as CSV text (header + one row per variant) and as JSON.
std::string resultsCsv(const Results& r, const Sweep& s);
nlohmann::json resultsJson(const Results& r, const Sweep& s);
// report.html: sortable table, Pareto chart of cycle time against max scallop, links.
std::string reportHtml(const Results& r, const Sweep& s);

// gather + chooseBest + every output file. best.ngc is removed when no variant passes.
Results collectSweep(const std::string& dir);

// Flattened numeric, boolean and string leaves of metrics.json ("scallop.max_mm"), without
// arrays, timing_s and the scene block.
void flattenMetrics(const nlohmann::json& m, const std::string& prefix,
                    std::vector<std::pair<std::string, nlohmann::json>>& out);

}  // namespace voxcam::sweep
