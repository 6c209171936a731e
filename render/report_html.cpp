#include "render/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "simulator/acceptance.h"

namespace voxcam::render {

using simulator::xmlEscape;  // junit.xml and report.html escape alike

namespace {

std::string numText(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string valueText(const nlohmann::json& v) {
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (v.is_number()) return numText(v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "null";
  return v.dump();
}

// Every leaf of the metrics as "key.path" → text. Arrays of scalars are shown inline (shortened),
// arrays of objects element by element (the first 20).
void flatten(const nlohmann::json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    if (j.empty()) out.push_back({prefix, "{}"});
    for (auto it = j.begin(); it != j.end(); ++it)
      flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
  } else if (j.is_array()) {
    bool scalars = true;
    for (const auto& e : j) scalars = scalars && !e.is_structured();
    if (scalars) {
      std::string s = "[";
      size_t n = 0;
      for (const auto& e : j) {
        if (n == 24) {
          s += ", ... (" + std::to_string(j.size()) + " values)";
          break;
        }
        s += (n++ ? ", " : "") + valueText(e);
      }
      out.push_back({prefix, s + "]"});
    } else {
      size_t i = 0;
      for (const auto& e : j) {
        if (i == 20) {
          out.push_back({prefix + "[...]", std::to_string(j.size()) + " entries in all"});
          break;
        }
        flatten(e, prefix + "[" + std::to_string(i++) + "]", out);
      }
      if (j.empty()) out.push_back({prefix, "[]"});
    }
  } else {
    out.push_back({prefix, valueText(j)});
  }
}

const nlohmann::json& at(const nlohmann::json& j, const char* k) {
  static const nlohmann::json kNull;
  return j.is_object() && j.contains(k) ? j[k] : kNull;
}

std::string duration(double s) {
  char buf[64];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%d h %02d min %02d s", int(s / 3600), int(s / 60) % 60,
                  int(s) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%d min %04.1f s", int(s / 60), std::fmod(s, 60.0));
  else
    std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

const char* kStyle = R"(body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}
h1{margin-bottom:4px}h2{border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:32px}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;font-size:14px}
th{background:#f0f0f0}.pass{color:#fff;background:#2a9d4b;font-weight:bold}.fail{color:#fff;background:#c0392b;font-weight:bold}
.verdict{display:inline-block;padding:6px 16px;font-size:20px;border-radius:4px}
figure{display:inline-block;margin:8px;vertical-align:top}figcaption{font-size:13px;color:#444}
img{border:1px solid #ddd;max-width:100%}td.num{text-align:right;font-family:monospace})";

}  // namespace

std::string base64(const std::vector<uint8_t>& b) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  s.reserve((b.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < b.size(); i += 3) {
    const uint32_t v = (uint32_t(b[i]) << 16) | (uint32_t(b[i + 1]) << 8) | b[i + 2];
    s += k[v >> 18], s += k[(v >> 12) & 63], s += k[(v >> 6) & 63], s += k[v & 63];
  }
  if (i + 1 == b.size()) {
    const uint32_t v = uint32_t(b[i]) << 16;
    s += k[v >> 18], s += k[(v >> 12) & 63], s += "==";
  } else if (i + 2 == b.size()) {
    const uint32_t v = (uint32_t(b[i]) << 16) | (uint32_t(b[i + 1]) << 8);
    s += k[v >> 18], s += k[(v >> 12) & 63], s += k[(v >> 6) & 63], s += '=';
  }
  return s;
}

std::string histogramSvg(const nlohmann::json& h, const DeviationScale& scale) {
  if (!h.is_object() || !h.contains("counts") || !h["counts"].is_array() || h["counts"].empty() ||
      !h.contains("min_mm") || !h.contains("bin_mm"))
    return "";
  const double min = h["min_mm"].get<double>(), bin = h["bin_mm"].get<double>();
  std::vector<double> counts;
  for (const auto& c : h["counts"]) counts.push_back(c.is_number() ? c.get<double>() : 0.0);
  const double maxCount = std::max(1.0, *std::max_element(counts.begin(), counts.end()));
  const int W = 720, H = 260, L = 60, B = 40, T = 12, R = 12;
  const double pw = W - L - R, ph = H - B - T, bw = pw / counts.size();
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" viewBox=\"0 0 " << W << " " << H << "\">";
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"#fafafa\" stroke=\"#999\"/>";
  for (size_t i = 0; i < counts.size(); ++i) {
    // Log scale: the tails (gouges) are few samples and must stay visible.
    const double v = counts[i] > 0 ? std::log10(1 + counts[i]) / std::log10(1 + maxCount) : 0;
    const Rgba c = deviationColor(min + (i + 0.5) * bin, scale);
    char col[16];
    std::snprintf(col, sizeof col, "#%02x%02x%02x", c[0], c[1], c[2]);
    s << "<rect x=\"" << numText(L + i * bw) << "\" y=\"" << numText(T + ph * (1 - v))
      << "\" width=\"" << numText(std::max(bw - 0.5, 0.5)) << "\" height=\"" << numText(ph * v)
      << "\" fill=\"" << col << "\"><title>" << numText(min + i * bin) << " .. "
      << numText(min + (i + 1) * bin) << " mm: " << numText(counts[i]) << "</title></rect>";
  }
  const double max = min + bin * counts.size();
  auto xOf = [&](double d) { return L + (d - min) / (max - min) * pw; };
  for (double d : {-scale.gougeLimit, 0.0, scale.residualLimit}) {
    if (d < min || d > max) continue;
    s << "<line x1=\"" << numText(xOf(d)) << "\" y1=\"" << T << "\" x2=\"" << numText(xOf(d))
      << "\" y2=\"" << T + ph << "\" stroke=\"#333\" stroke-dasharray=\"4 3\"/>";
    s << "<text x=\"" << numText(xOf(d)) << "\" y=\"" << H - 22
      << "\" font-size=\"11\" text-anchor=\"middle\">" << xmlEscape(formatMm(d)) << "</text>";
  }
  s << "<text x=\"" << L << "\" y=\"" << H - 6 << "\" font-size=\"12\">" << numText(min)
    << " mm</text>";
  s << "<text x=\"" << W - R << "\" y=\"" << H - 6 << "\" font-size=\"12\" text-anchor=\"end\">"
    << numText(max) << " mm</text>";
  s << "<text x=\"" << L + pw / 2 << "\" y=\"" << H - 6
    << "\" font-size=\"12\" text-anchor=\"middle\">deviation (mm, &lt; 0 gouge, &gt; 0 residual)"
       "</text>";
  s << "<text x=\"14\" y=\"" << T + ph / 2 << "\" font-size=\"12\" transform=\"rotate(-90 14 "
    << T + ph / 2 << ")\" text-anchor=\"middle\">samples (log)</text>";
  s << "<text x=\"" << L - 4 << "\" y=\"" << T + 10 << "\" font-size=\"11\" text-anchor=\"end\">"
    << numText(maxCount) << "</text>";
  s << "</svg>";
  return s.str();
}

// The collisions block of metrics.json (issue 20) at the top of the report: counts per class,
// the events (worst first within their class) with the G-code lines around each, clearance and
// needed stick-out per tool.
static void collisionsSection(std::ostringstream& h, const nlohmann::json& m) {
  const nlohmann::json& c = at(m, "collisions");
  if (!c.is_object()) return;
  h << "<h2>Collisions</h2>\n";
  const size_t count = at(c, "count").is_number() ? at(c, "count").get<size_t>() : 0;
  h << "<p>"
    << (count == 0 ? "No collisions."
                   : std::to_string(count) + " collision" + (count == 1 ? "" : "s") + ".")
    << "</p>\n";
  if (at(c, "by_class").is_object()) {
    h << "<table><tr>";
    for (const auto& [k, v] : at(c, "by_class").items()) h << "<th>" << xmlEscape(k) << "</th>";
    h << "</tr>\n<tr>";
    for (const auto& [k, v] : at(c, "by_class").items())
      h << "<td class=\"num " << (v.is_number() && v.get<double>() > 0 ? "fail" : "pass") << "\">"
        << xmlEscape(valueText(v)) << "</td>";
    h << "</tr></table>\n";
  }
  // The program's lines, for the context of each event.
  std::vector<std::string> lines;
  const nlohmann::json& in = at(m, "inputs");
  if (count > 0 && at(in, "gcode").is_string()) {
    std::ifstream f(at(in, "gcode").get<std::string>());
    for (std::string l; std::getline(f, l) && lines.size() < 5000000;) lines.push_back(l);
  }
  const nlohmann::json& ev = at(c, "events");
  if (ev.is_array() && !ev.empty()) {
    h << "<table><tr><th>class</th><th>tool</th><th>line</th><th>at (mm)</th><th>depth "
         "(mm)</th><th>volume (mm³)</th><th>program</th></tr>\n";
    size_t shown = 0;
    for (const auto& e : ev) {
      if (++shown > 25) break;
      std::string where;
      if (at(e, "at").is_array())
        for (const auto& x : at(e, "at"))
          where += (where.empty() ? "" : ", ") + numText(x.is_number() ? x.get<double>() : 0);
      const int line = at(e, "line").is_number() ? at(e, "line").get<int>() : 0;
      std::string ctx;
      for (int l = std::max(1, line - 2); line > 0 && l <= line + 2 && l <= int(lines.size()); ++l)
        ctx += (l == line ? "&gt; " : "&nbsp; ") + std::to_string(l) + ": " +
               xmlEscape(lines[size_t(l - 1)]) + "<br>";
      std::string cls = valueText(at(e, "class"));
      if (at(e, "part").is_string()) cls += " (" + at(e, "part").get<std::string>() + ")";
      h << "<tr><td class=\"fail\">" << xmlEscape(cls) << "</td><td>"
        << xmlEscape(valueText(at(e, "tool"))) << "</td><td class=\"num\">" << line << "</td><td>"
        << xmlEscape(where) << "</td><td class=\"num\">" << xmlEscape(valueText(at(e, "depth_mm")))
        << "</td><td class=\"num\">" << xmlEscape(valueText(at(e, "volume_mm3")))
        << "</td><td><code>" << ctx << "</code></td></tr>\n";
    }
    h << "</table>\n";
  }
  const nlohmann::json& cl = at(c, "min_clearance_mm");
  if (cl.is_object() && !cl.empty()) {
    const nlohmann::json& need = at(c, "needed_stickout_mm");
    h << "<table><tr><th>tool</th><th>holder clearance (mm)</th><th>shank clearance "
         "(mm)</th><th>line</th><th>needed stick-out (mm)</th></tr>\n";
    for (const auto& [tool, v] : cl.items())
      h << "<tr><td>" << xmlEscape(tool) << "</td><td class=\"num\">"
        << xmlEscape(valueText(at(v, "holder"))) << "</td><td class=\"num\">"
        << xmlEscape(valueText(at(v, "shank"))) << "</td><td class=\"num\">"
        << xmlEscape(valueText(at(v, "line"))) << "</td><td class=\"num\">"
        << xmlEscape(need.is_object() && need.contains(tool) ? valueText(need[tool]) : "")
        << "</td></tr>\n";
    h << "</table>\n<p>Clearances are measured within " << xmlEscape(valueText(at(c, "horizon_mm")))
      << " mm (null: nothing came that close).</p>\n";
  }
}

std::string reportHtml(const ReportContent& c) {
  const nlohmann::json& m = c.metrics;
  const nlohmann::json& in = at(m, "inputs");
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<title>voxcam report</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n";
  h << "<h1>voxcam verification report</h1>\n";
  const std::string verdict =
      at(m, "verdict").is_string() ? at(m, "verdict").get<std::string>() : "";
  if (!verdict.empty())
    h << "<p><span class=\"verdict " << (verdict == "pass" ? "pass" : "fail") << "\">"
      << xmlEscape(verdict == "pass" ? "PASS" : "FAIL") << "</span></p>\n";

  collisionsSection(h, m);

  // Scene and tools.
  h << "<h2>Scene and tools</h2>\n<table>\n";
  auto row = [&](const std::string& k, const std::string& v) {
    h << "<tr><th>" << xmlEscape(k) << "</th><td>" << xmlEscape(v) << "</td></tr>\n";
  };
  for (const char* k : {"part", "gcode", "blank", "units_in"})
    if (at(in, k).is_string()) row(k, at(in, k).get<std::string>());
  if (at(in, "tools").is_array()) {
    std::string t;
    for (const auto& e : at(in, "tools")) t += (t.empty() ? "" : ", ") + valueText(e);
    row("tools", t.empty() ? "(from the program's header)" : t);
  }
  for (const char* k : {"voxel_mm", "uncertainty_mm", "backend", "moves", "removed_volume_mm3"})
    if (!at(m, k).is_null()) row(k, valueText(at(m, k)));
  h << "</table>\n";

  // Cycle time.
  h << "<h2>Cycle time</h2>\n";
  if (at(m, "cycle_time_s").is_number())
    h << "<p>cycle_time_s: <b>" << numText(at(m, "cycle_time_s").get<double>()) << " s</b> ("
      << xmlEscape(duration(at(m, "cycle_time_s").get<double>())) << ")</p>\n";
  if (at(m, "cycle_time").is_object()) {
    h << "<table><tr><th>part</th><th>seconds</th></tr>\n";
    std::vector<std::pair<std::string, std::string>> ct;
    nlohmann::json parts = at(m, "cycle_time");
    parts.erase("per_operation");  // its own table below
    flatten(parts, "cycle_time", ct);
    for (const auto& [k, v] : ct)
      h << "<tr><td>" << xmlEscape(k) << "</td><td class=\"num\">" << xmlEscape(v)
        << "</td></tr>\n";
    h << "</table>\n";
    // Per operation: between tool changes and the headings posts write ("(2D Adaptive1)").
    const nlohmann::json& ops = at(at(m, "cycle_time"), "per_operation");
    if (ops.is_array() && !ops.empty()) {
      h << "<table><tr><th>operation</th><th>tool</th><th>line</th><th>seconds</th>"
           "<th>time</th></tr>\n";
      for (const auto& o : ops) {
        const double sec = at(o, "seconds").is_number() ? at(o, "seconds").get<double>() : 0.0;
        h << "<tr><td>" << xmlEscape(valueText(at(o, "name"))) << "</td><td>"
          << xmlEscape(valueText(at(o, "tool"))) << "</td><td class=\"num\">"
          << xmlEscape(valueText(at(o, "line"))) << "</td><td class=\"num\">" << numText(sec)
          << "</td><td>" << xmlEscape(duration(sec)) << "</td></tr>\n";
      }
      h << "</table>\n";
    }
  }

  // Checks.
  h << "<h2>Checks</h2>\n";
  if (at(m, "checks").is_array() && !at(m, "checks").empty()) {
    h << "<table><tr><th>check</th><th>limit</th><th>value</th><th>result</th></tr>\n";
    for (const auto& ck : at(m, "checks")) {
      const bool pass = ck.is_object() && ck.value("pass", false);
      h << "<tr><td>" << xmlEscape(valueText(at(ck, "name"))) << "</td><td class=\"num\">"
        << xmlEscape(valueText(at(ck, "limit"))) << "</td><td class=\"num\">"
        << xmlEscape(valueText(at(ck, "value"))) << "</td><td class=\"" << (pass ? "pass" : "fail")
        << "\">" << (pass ? "pass" : "fail") << "</td></tr>\n";
    }
    h << "</table>\n";
  } else {
    h << "<p>No acceptance checks (simulation only).</p>\n";
  }

  // Histogram.
  const std::string svg = histogramSvg(at(m, "deviation_histogram"), c.scale);
  if (!svg.empty()) h << "<h2>Deviation histogram</h2>\n" << svg << "\n";

  // Images: views and toolpath first, then developed map; close-ups with the gouge list.
  auto figure = [&](const ReportImage& im) {
    h << "<figure><img alt=\"" << xmlEscape(im.title) << "\" src=\"data:image/png;base64,"
      << base64(im.png) << "\"><figcaption>" << xmlEscape(im.file) << ": " << xmlEscape(im.title)
      << "</figcaption></figure>\n";
  };
  auto isCloseup = [&](size_t i) {
    return std::find(c.closeupOf.begin(), c.closeupOf.end(), int(i)) != c.closeupOf.end();
  };
  h << "<h2>Views</h2>\n";
  if (c.hasScale)
    h << "<p>Stock coloured by deviation from the part: red gouge (beyond "
      << xmlEscape(formatMm(c.scale.gougeLimit)) << " mm into the part), green within tolerance, "
      << "blue residual stock (beyond " << xmlEscape(formatMm(c.scale.residualLimit))
      << " mm).</p>\n";
  for (size_t i = 0; i < c.images.size(); ++i)
    if (!isCloseup(i)) figure(c.images[i]);

  // Worst gouges.
  h << "<h2>Worst gouges</h2>\n";
  const nlohmann::json& worst = at(at(m, "gouge"), "worst");
  if (worst.is_array() && !worst.empty()) {
    h << "<table><tr><th>#</th><th>depth_mm</th><th>at (mm)</th><th>lines</th></tr>\n";
    int k = 0;
    for (const auto& g : worst)
      h << "<tr><td>" << ++k << "</td><td class=\"num\">" << xmlEscape(valueText(at(g, "depth_mm")))
        << "</td><td>" << xmlEscape(valueText(at(g, "at"))) << "</td><td>"
        << xmlEscape(valueText(at(g, "lines"))) << "</td></tr>\n";
    h << "</table>\n";
    for (int i : c.closeupOf) figure(c.images[size_t(i)]);
  } else {
    h << "<p>No gouges.</p>\n";
  }

  if (at(m, "findings").is_array() && !at(m, "findings").empty()) {
    h << "<h2>Findings</h2>\n<table><tr><th>kind</th><th>line</th><th>message</th></tr>\n";
    for (const auto& f : at(m, "findings"))
      h << "<tr><td>" << xmlEscape(valueText(at(f, "kind"))) << "</td><td>"
        << xmlEscape(valueText(at(f, "line"))) << "</td><td>"
        << xmlEscape(valueText(at(f, "message"))) << "</td></tr>\n";
    h << "</table>\n";
  }

  // Every metric, flattened.
  h << "<h2>All metrics</h2>\n<table><tr><th>metric</th><th>value</th></tr>\n";
  std::vector<std::pair<std::string, std::string>> all;
  flatten(m, "", all);
  for (const auto& [k, v] : all)
    h << "<tr><td>" << xmlEscape(k) << "</td><td class=\"num\">" << xmlEscape(v) << "</td></tr>\n";
  h << "</table>\n";
  h << "<p style=\"color:#888;font-size:12px\">Rendered off-screen by " << xmlEscape(c.glRenderer)
    << " in " << numText(c.renderSeconds) << " s.</p>\n";
  h << "</body>\n</html>\n";
  return h.str();
}

}  // namespace voxcam::render
