#include "simulator/optimize_report.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "core/file_io.h"

namespace voxcam::simulator {

namespace {

std::string num(double x, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// One panel: column `col` of the before and after series against time.
std::string panel(const nlohmann::json& before, const nlohmann::json& after, int col,
                  const std::string& title, double tMax, int y0) {
  const double W = 900, H = 150, L = 70;
  double vMax = 0;
  for (const auto* s : {&before, &after})
    for (const auto& p : *s) vMax = std::max(vMax, p[size_t(col)].get<double>());
  if (!(vMax > 0)) vMax = 1;
  std::ostringstream o;
  o << "<g transform=\"translate(0," << y0 << ")\">";
  o << "<text x=\"" << L << "\" y=\"14\" font-size=\"13\">" << title << " (max " << num(vMax)
    << ")</text>";
  o << "<rect x=\"" << L << "\" y=\"20\" width=\"" << W << "\" height=\"" << H
    << "\" fill=\"none\" stroke=\"#999\"/>";
  auto line = [&](const nlohmann::json& s, const char* colour) {
    if (s.empty()) return;
    o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.2\" points=\"";
    for (const auto& p : s) {
      const double x = L + W * p[0].get<double>() / tMax;
      const double y = 20 + H - H * p[size_t(col)].get<double>() / vMax;
      o << num(x, "%.1f") << "," << num(y, "%.1f") << " ";
    }
    o << "\"/>";
  };
  line(before, "#1f77b4");
  if (col != 3) line(after, "#d62728");
  o << "<text x=\"" << L - 5 << "\" y=\"" << 20 + H << "\" font-size=\"11\" "
    << "text-anchor=\"end\">0</text>";
  o << "<text x=\"" << L - 5 << "\" y=\"30\" font-size=\"11\" text-anchor=\"end\">" << num(vMax)
    << "</text></g>";
  return o.str();
}

}  // namespace

void writeOptimizeReport(const nlohmann::json& m, const std::string& path) {
  const nlohmann::json fo = m.value("feed_optimization", nlohmann::json::object());
  const nlohmann::json ct = fo.value("cycle_time_s", nlohmann::json::object());
  const nlohmann::json chart = fo.value("chart", nlohmann::json::object());
  const nlohmann::json before = chart.value("before", nlohmann::json::array());
  const nlohmann::json after = chart.value("after", nlohmann::json::array());
  double tMax = 1e-9;
  for (const auto* s : {&before, &after})
    for (const auto& p : *s) tMax = std::max(tMax, p[0].get<double>());
  std::ostringstream h;
  h << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>voxcam optimize</title>"
    << "<style>body{font-family:sans-serif;margin:2em}td,th{padding:2px 10px;text-align:left}"
    << ".pass{color:#080}.fail{color:#c00}</style></head><body>";
  const double b = ct.value("before", 0.0), a = ct.value("after", 0.0);
  h << "<h1>Feed optimisation: cycle time " << num(b, "%.1f") << " s &rarr; " << num(a, "%.1f")
    << " s (" << num(ct.value("saving_pct", 0.0), "%.1f") << " % saved)</h1>";
  const std::string verdict = m.value("verdict", "fail");
  const nlohmann::json proof = fo.value("proof", nlohmann::json::object());
  h << "<p class=\"" << verdict << "\">Proof: stock "
    << (proof.value("stock_identical", false) ? "byte-identical" : "DIFFERS") << " ("
    << proof.value("differing_voxels", size_t(0)) << " voxels differ), geometry "
    << (proof.value("geometry_identical", false) ? "identical move by move" : "DIFFERS")
    << "; verdict " << verdict << "</p><table>";
  auto row = [&](const std::string& k, const std::string& v) {
    h << "<tr><th>" << k << "</th><td>" << v << "</td></tr>";
  };
  row("target", fo.value("target", nlohmann::json::object()).dump());
  const auto fr = fo.value("feed_range", nlohmann::json::array({0, 0}));
  row("feed range written",
      num(fr[0].get<double>()) + " .. " + num(fr[1].get<double>()) + " mm/min");
  row("lines changed", std::to_string(fo.value("lines_changed", 0)));
  row("moves split", std::to_string(fo.value("moves_split", 0)) + " (" +
                         std::to_string(fo.value("pieces_added", 0)) + " pieces added)");
  row("air moves re-fed", std::to_string(fo.value("air_moves", 0)));
  const auto hex = fo.value("peak_hex_mm", nlohmann::json::object());
  row("peak chip thickness",
      num(hex.value("before", 0.0)) + " &rarr; " + num(hex.value("after", 0.0)) + " mm");
  if (fo.contains("peak_power_kw"))
    row("peak power", num(fo["peak_power_kw"].value("before", 0.0)) + " &rarr; " +
                          num(fo["peak_power_kw"].value("after", 0.0)) + " kW");
  const nlohmann::json perTool = fo.value("per_tool_s", nlohmann::json::object());
  for (const auto& [tool, v] : perTool.items())
    row("cycle time " + tool, num(v.value("before", 0.0), "%.1f") + " &rarr; " +
                                  num(v.value("after", 0.0), "%.1f") + " s");
  h << "</table><p><span style=\"color:#1f77b4\">&#9632; before</span> "
    << "<span style=\"color:#d62728\">&#9632; after</span>; time along the program at the "
    << "programmed feeds (s, 0 .. " << num(tMax, "%.1f") << ")</p>";
  h << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1000\" height=\"560\">";
  h << panel(before, after, 3, "engagement angle (deg)", tMax, 0);
  h << panel(before, after, 2, "max chip thickness hex (mm)", tMax, 185);
  h << panel(before, after, 1, "feed (mm/min)", tMax, 370);
  h << "</svg></body></html>\n";
  const std::string text = h.str();
  writeFileAtomic(
      path, [&](std::ostream& f) { f << text; }, "report");
}

}  // namespace voxcam::simulator
