// report.html of a sweep: one self-contained page (no scripts from elsewhere) with the winner,
// a Pareto chart of cycle time against max scallop and the results table, sortable by any column.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "tools/sweep/collect.h"
#include "tools/sweep/scene_path.h"

using nlohmann::json;

namespace voxcam::sweep {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string num(double v, const char* fmt = "%.4g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string cell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return num(v.get<double>(), "%.6g");
  return v.dump();
}

struct Point {
  double x, y;
  size_t row;
};

// Cycle time (x) against max scallop (y) of every finished variant; the passing ones no other
// passing one beats on both axes joined as the Pareto front.
std::string paretoSvg(const Results& r, const Sweep& s) {
  std::vector<Point> pts;
  for (size_t i = 0; i < r.rows.size(); ++i) {
    const json* x = findAtPath(r.rows[i].metrics, "cycle_time_s");
    const json* y = findAtPath(r.rows[i].metrics, "scallop.max_mm");
    if (x && y && x->is_number() && y->is_number())
      pts.push_back({x->get<double>(), y->get<double>(), i});
  }
  if (pts.empty()) return "<p>No finished variant with cycle time and scallop to chart.</p>";
  double x0 = pts[0].x, x1 = x0, y0 = pts[0].y, y1 = y0;
  for (const auto& p : pts) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  // The base scene's scallop limit, drawn across: what separates green from red (unless a
  // variant changes it).
  const json* limit = findAtPath(s.scene, "acceptance.max_scallop_mm");
  const bool hasLimit = limit && limit->is_number();
  if (hasLimit) y0 = std::min(y0, limit->get<double>()), y1 = std::max(y1, limit->get<double>());
  const double padX = std::max((x1 - x0) * 0.08, 1e-9 + std::abs(x0) * 0.05);
  const double padY = std::max((y1 - y0) * 0.08, 1e-9 + std::abs(y0) * 0.05);
  x0 -= padX, x1 += padX, y0 = std::max(0.0, y0 - padY), y1 += padY;
  const int W = 640, H = 400, L = 70, B = 50, T = 20, R = 20;
  auto sx = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  auto sy = [&](double y) { return H - B - (y - y0) / (y1 - y0) * (H - B - T); };
  std::string svg = "<svg xmlns='http://www.w3.org/2000/svg' width='" + std::to_string(W) +
                    "' height='" + std::to_string(H) + "' class='chart'>";
  svg += "<rect x='" + std::to_string(L) + "' y='" + std::to_string(T) + "' width='" +
         std::to_string(W - L - R) + "' height='" + std::to_string(H - B - T) +
         "' fill='none' stroke='#999'/>";
  for (int i = 0; i <= 4; ++i) {
    const double xv = x0 + (x1 - x0) * i / 4, yv = y0 + (y1 - y0) * i / 4;
    svg += "<text x='" + num(sx(xv), "%.1f") + "' y='" + std::to_string(H - B + 18) +
           "' text-anchor='middle'>" + num(xv) + "</text>";
    svg += "<text x='" + std::to_string(L - 6) + "' y='" + num(sy(yv) + 4, "%.1f") +
           "' text-anchor='end'>" + num(yv) + "</text>";
  }
  svg += "<text x='" + std::to_string((W + L) / 2) + "' y='" + std::to_string(H - 8) +
         "' text-anchor='middle'>cycle time (s)</text>";
  svg += "<text transform='rotate(-90)' x='" + std::to_string(-(H - B + T) / 2) +
         "' y='16' text-anchor='middle'>max scallop (mm)</text>";
  if (hasLimit) {
    const std::string y = num(sy(limit->get<double>()), "%.1f");
    svg += "<line x1='" + std::to_string(L) + "' x2='" + std::to_string(W - R) + "' y1='" + y +
           "' y2='" + y + "' stroke='#d33' stroke-dasharray='2 4'/><text x='" +
           std::to_string(W - R - 4) + "' y='" + y + "' dy='-4' text-anchor='end' fill='#b11'>" +
           "scallop limit " + num(limit->get<double>()) + " mm</text>";
  }
  std::vector<Point> front;
  for (const auto& p : pts) {
    if (r.rows[p.row].status != "pass") continue;
    bool dominated = false;
    for (const auto& q : pts)
      if (r.rows[q.row].status == "pass" && q.x <= p.x && q.y <= p.y && (q.x < p.x || q.y < p.y))
        dominated = true;
    if (!dominated) front.push_back(p);
  }
  std::sort(front.begin(), front.end(), [](const Point& a, const Point& b) { return a.x < b.x; });
  if (front.size() > 1) {
    svg += "<polyline fill='none' stroke='#2a7' stroke-dasharray='4 3' points='";
    for (const auto& p : front) svg += num(sx(p.x), "%.1f") + "," + num(sy(p.y), "%.1f") + " ";
    svg += "'/>";
  }
  for (const auto& p : pts) {
    const ResultRow& row = r.rows[p.row];
    const bool pass = row.status == "pass";
    const std::string k = std::to_string(row.variant);
    svg += "<a href='#v" + k + "'><circle cx='" + num(sx(p.x), "%.1f") + "' cy='" +
           num(sy(p.y), "%.1f") + "' r='5' fill='" + (pass ? "#2a7" : "#d33") +
           "'><title>variant " + k + ": " + row.status + ", " + num(p.x) + " s, " + num(p.y) +
           " mm</title></circle></a>";
    if (r.best && *r.best == p.row)
      svg += "<circle cx='" + num(sx(p.x), "%.1f") + "' cy='" + num(sy(p.y), "%.1f") +
             "' r='10' fill='none' stroke='#000' stroke-width='2'/><text x='" +
             num(sx(p.x) + 12, "%.1f") + "' y='" + num(sy(p.y) - 10, "%.1f") + "'>best (" + k +
             ")</text>";
  }
  return svg + "</svg>";
}

const char* kScript = R"(<script>
function sortBy(th){const t=th.closest('table'),i=[...th.parentNode.children].indexOf(th);
const asc=th.dataset.dir!=='asc';th.dataset.dir=asc?'asc':'desc';
const rows=[...t.tBodies[0].rows];rows.sort((a,b)=>{const x=a.cells[i].dataset.v??a.cells[i].textContent,
y=b.cells[i].dataset.v??b.cells[i].textContent,nx=parseFloat(x),ny=parseFloat(y);
const c=(!isNaN(nx)&&!isNaN(ny))?nx-ny:x.localeCompare(y);return asc?c:-c;});
rows.forEach(r=>t.tBodies[0].appendChild(r));}
</script>)";

}  // namespace

std::string reportHtml(const Results& r, const Sweep& s) {
  std::string h = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>sweep " + esc(s.name) +
                  "</title><style>"
                  "body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;"
                  "font-size:13px}th,td{border:1px solid #ccc;padding:2px 6px;text-align:right}"
                  "th{cursor:pointer;background:#eee;position:sticky;top:0}"
                  "tr.pass td.st{color:#171}tr.fail td.st,tr.failed td.st,tr.missing td.st"
                  "{color:#b11}tr.best{background:#efe}.chart text{font-size:11px}"
                  "</style>" +
                  std::string(kScript) + "</head><body>";
  h += "<h1>Sweep " + esc(s.name) + "</h1><p>" + std::to_string(r.rows.size()) +
       " variants: " + std::to_string(r.pass) + " pass, " + std::to_string(r.fail) +
       " fail acceptance, " + std::to_string(r.failed.size()) + " failed to run, " +
       std::to_string(r.missing.size()) +
       " missing. Objective: " + (s.objective.minimize ? "minimise " : "maximise ") +
       esc(s.objective.metric) + " among the passing variants.</p>";
  h += "<p><b>" + std::string(r.best ? "Best: " : "No best: ") + "</b>" + esc(r.why) +
       (r.best ? " (<a href='best.ngc'>best.ngc</a>, <a href='best.json'>best.json</a>)" : "") +
       "</p>";
  h += "<h2>Cycle time against max scallop</h2>" + paretoSvg(r, s) +
       "<p>Green: passes the acceptance spec; red: fails it. The dashed line joins the passing "
       "variants that no other passing variant beats on both.</p>";
  std::vector<std::string> cols = {"cycle_time_s", "gouge.max_depth_mm", "scallop.max_mm",
                                   "residual.max_mm", "uncut.area_mm2"};
  cols.erase(std::remove_if(cols.begin(), cols.end(),
                            [&](const std::string& c) {
                              return std::find(r.metrics.begin(), r.metrics.end(), c) ==
                                     r.metrics.end();
                            }),
             cols.end());
  for (const auto& m : r.metrics)
    if (std::find(cols.begin(), cols.end(), m) == cols.end()) cols.push_back(m);
  h += "<h2>Variants</h2><p>Click a heading to sort.</p><table><thead><tr><th "
       "onclick='sortBy(this)'>"
       "variant</th><th onclick='sortBy(this)'>status</th>";
  for (const auto& k : r.keys) h += "<th onclick='sortBy(this)'>" + esc(k) + "</th>";
  for (const auto& c : cols) h += "<th onclick='sortBy(this)'>" + esc(c) + "</th>";
  h += "<th onclick='sortBy(this)'>plan s</th><th onclick='sortBy(this)'>simulate s</th>"
       "<th onclick='sortBy(this)'>engine</th><th onclick='sortBy(this)'>host</th><th>report</th>"
       "<th>why</th></tr></thead><tbody>";
  for (size_t i = 0; i < r.rows.size(); ++i) {
    const ResultRow& row = r.rows[i];
    const std::string k = std::to_string(row.variant);
    std::map<std::string, json> flat;
    {
      std::vector<std::pair<std::string, json>> v;
      flattenMetrics(row.metrics, "", v);
      flat.insert(v.begin(), v.end());
    }
    h += "<tr id='v" + k + "' class='" + row.status + (r.best && *r.best == i ? " best" : "") +
         "'><td>" + k + "</td><td class='st'>" + row.status + "</td>";
    for (const auto& key : r.keys) {
      std::string v;
      for (const auto& [pk, pv] : s.variants[row.variant].params)
        if (pk == key) v = cell(pv);
      h += "<td>" + esc(v) + "</td>";
    }
    for (const auto& c : cols) {
      const auto it = flat.find(c);
      h += "<td>" + (it == flat.end() ? std::string() : esc(cell(it->second))) + "</td>";
    }
    const json* plan = findAtPath(row.metrics, "timing_s.plan");
    const json* sim = findAtPath(row.metrics, "timing_s.simulate");
    h += "<td>" + (plan ? esc(cell(*plan)) : "") + "</td><td>" + (sim ? esc(cell(*sim)) : "") +
         "</td><td>" + esc(cell(row.task.value("engine", json()))) + "</td><td>" +
         esc(cell(row.task.value("host", json()))) + "</td>";
    const std::string rep = row.task.value("report", "");
    const std::string base = "variants/" + k + "/";
    if (!rep.empty())
      h += "<td><a href='" + esc(base + rep) + "'>report</a></td>";
    else if (row.status == "pass" || row.status == "fail")
      h += "<td><a href='" + esc(base) + "metrics.json'>metrics</a></td>";
    else
      h += "<td><a href='logs/" + k + ".err'>stderr</a></td>";
    h += "<td style='text-align:left'>" + esc(row.reason) + "</td></tr>";
  }
  return h + "</tbody></table></body></html>\n";
}

}  // namespace voxcam::sweep
