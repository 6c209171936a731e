#include "simulator/optimize_job.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/errors.h"
#include "core/file_io.h"
#include "gcode/arc.h"
#include "simulator/removal_impl.h"

namespace voxcam::simulator {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string toolKey(int n) {
  std::string s = "T";
  s += std::to_string(n);
  return s;
}

std::string fmtCoord(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", x);
  std::string s = b;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0" || s.empty()) s = "0";
  return s;
}

std::string fmtFeed(double f) {
  char b[64];
  if (f == std::round(f))
    std::snprintf(b, sizeof b, "%.0f", f);
  else
    std::snprintf(b, sizeof b, "%.6g", f);
  return b;
}

std::string fmt3(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", x);
  return b;
}

// One word of a line's code part: letter, value, and where its number text is.
struct Word {
  char letter;
  double value;
  size_t numBegin, numEnd;
};

struct ParsedLine {
  std::vector<Word> words;
  bool complex = false;  // expressions, parameters, o-words: not parsed
  size_t codeEnd = 0;    // where the code part ends (a trailing comment starts)
};

ParsedLine parseLine(const std::string& s) {
  ParsedLine p;
  size_t i = 0;
  size_t lastCode = 0;
  const size_t n = s.size();
  while (i < n) {
    const char c = s[i];
    if (c == '(') {
      const size_t e = s.find(')', i);
      i = e == std::string::npos ? n : e + 1;
      continue;
    }
    if (c == ';') break;
    if (c == ' ' || c == '\t' || c == '\r') {
      ++i;
      continue;
    }
    if (c == '%') {
      ++i;
      lastCode = i;
      continue;
    }
    if (c == '[' || c == '#' || c == 'o' || c == 'O') {
      p.complex = true;
      ++i;
      lastCode = i;
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(c))) {
      Word w{char(std::toupper(static_cast<unsigned char>(c))), 0, 0, 0};
      size_t j = i + 1;
      while (j < n && (s[j] == ' ' || s[j] == '\t')) ++j;
      w.numBegin = j;
      if (j < n && (s[j] == '+' || s[j] == '-')) ++j;
      while (j < n && (std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.')) ++j;
      w.numEnd = j;
      if (w.numEnd == w.numBegin || (j < n && (s[j] == '[' || s[j] == '#'))) {
        p.complex = true;
        i = std::max(j, i + 1);
        lastCode = i;
        continue;
      }
      try {
        w.value = std::stod(s.substr(w.numBegin, w.numEnd - w.numBegin));
      } catch (const std::exception&) {
        p.complex = true;
      }
      p.words.push_back(w);
      i = j;
      lastCode = j;
      continue;
    }
    p.complex = true;  // anything else: not a plain word
    ++i;
    lastCode = i;
  }
  p.codeEnd = lastCode;
  return p;
}

const Word* findWord(const ParsedLine& p, char l) {
  for (const Word& w : p.words)
    if (w.letter == l) return &w;
  return nullptr;
}

bool hasG(const ParsedLine& p, double g) {
  for (const Word& w : p.words)
    if (w.letter == 'G' && std::abs(w.value - g) < 1e-9) return true;
  return false;
}

// Feed that holds the targets for a cut of cross-section `area` (mm²) whose chip thickness is
// k·fz (max) and hmf·fz (mean); +inf when no target binds.
double holdingFeed(const FeedTargets& t, double area, double k, double hmf, int flutes,
                   double rpm) {
  double f = std::numeric_limits<double>::infinity();
  double chip = t.chipLoadMm > 0 ? t.chipLoadMm : (t.material ? t.material->chipLoadMm : 0);
  if (chip > 0 && flutes > 0 && rpm > 0 && k > 1e-9) f = std::min(f, chip * flutes * rpm / k);
  if (t.mrrMm3Min > 0 && area > 1e-12) f = std::min(f, t.mrrMm3Min / area);
  if (t.material && t.material->maxPowerKw > 0 && area > 1e-12 && flutes > 0 && rpm > 0 &&
      hmf > 1e-9) {
    // P = kc1.1·(hmf·F/(z·n))^(−mc)·A·F/60e6 = Pmax, solved for F.
    const double mc = t.material->mc;
    const double c = t.material->kc11 * std::pow(hmf / (flutes * rpm), -mc) * area / 60e6;
    f = std::min(f, std::pow(t.material->maxPowerKw / c, 1.0 / (1.0 - mc)));
  }
  return f;
}

double hmFactor(const MoveEngagement& e) {
  const double phi = e.theta2 - e.theta1;
  double h = phi > 1e-9 ? (std::cos(e.theta1) - std::cos(e.theta2)) / phi : 0;
  if (e.descent > 0) h = std::max(h * std::cos(e.descent), std::sin(e.descent));
  return h;
}

double moveTime(const gcode::Move& m, double feed) {
  if (!(feed > 0)) return 0;
  const double len = m.kind == gcode::MoveKind::Arc ? gcode::arcLength(m)
                                                    : (m.to.head<3>() - m.from.head<3>()).norm();
  return 60.0 * len / feed;
}

// Moves a piece boundary found on the smoothed feeds (bb) to the safe side of the change:
// where the engagement starts to grow (the feed drops: `dropping`) or has finished shrinking.
// With a change of the cut's height the raw per-bin ap (heights of the voxels the tool's front
// reaches there) shows the change to the voxel; otherwise the boundary moves by the smoothing's
// half width.
size_t refineBoundary(const std::vector<double>& ap, const std::vector<double>& area, size_t start,
                      size_t bb, size_t end, bool dropping, int half, double v, bool fromAir,
                      bool toAir) {
  const size_t h = size_t(half);
  // Air on one side: the boundary goes two bins beyond the last (first) bin that removes
  // anything, so the air feed never meets material.
  auto cutting = [&](size_t q) { return ap[q] > 0 || area[q] >= 0.25 * v * v; };
  if (fromAir) {
    size_t first = SIZE_MAX;
    int air = 0;
    for (size_t q = std::min(bb + h, end - 1) + 1; q-- > start + 1;) {
      if (cutting(q)) {
        first = q;
        air = 0;
      } else if (++air >= 3 && first != SIZE_MAX) {
        break;
      }
    }
    if (first != SIZE_MAX) return std::max(start + 1, first >= 2 ? first - 2 : 0);
  }
  if (toAir) {
    size_t last = SIZE_MAX;
    int air = 0;
    for (size_t q = bb > h ? std::max(start, bb - h) : start; q < end; ++q) {
      if (cutting(q)) {
        last = q;
        air = 0;
      } else if (++air >= 3 && last != SIZE_MAX) {
        break;
      }
    }
    if (last != SIZE_MAX) return std::min(end - 1, last + 3);
  }
  auto median = [&](size_t a, size_t z) {
    std::vector<double> x(ap.begin() + std::ptrdiff_t(a), ap.begin() + std::ptrdiff_t(z));
    x.erase(std::remove(x.begin(), x.end(), 0.0), x.end());
    if (x.empty()) return -1.0;
    std::nth_element(x.begin(), x.begin() + std::ptrdiff_t(x.size() / 2), x.end());
    return x[x.size() / 2];
  };
  const size_t w = 2 * h + 1;
  if (dropping) {
    // Old (lower) level before the blur; the first bin of the run of higher ap ending at bb.
    const size_t a = start, z = bb > w ? std::max(start, bb - w) : start;
    const double old = z > a ? median(a, z) : -1;
    if (old > 0) {
      size_t k = std::min(bb + h, end > 0 ? end - 1 : 0);
      size_t first = SIZE_MAX;
      int low = 0;
      for (size_t q = k + 1; q-- > start + 1;) {
        if (ap[q] > old + 1.5 * v) {
          first = q;
          low = 0;
        } else if (++low >= 3 && first != SIZE_MAX) {
          break;
        }
      }
      if (first != SIZE_MAX && first + 4 * w >= bb) return first;
    }
    return bb > start + h ? bb - h : start + 1;
  }
  // Rising feed: the old (higher) ap level after bb's blur is the new level; keep the old piece
  // until the last bin of raised ap.
  const size_t a = std::min(end, bb + w), z = std::min(end, bb + 2 * w + 1);
  const double now = z > a ? median(a, z) : -1;
  if (now > 0) {
    size_t last = SIZE_MAX;
    int low = 0;
    const size_t from = bb > w ? bb - w : start;
    for (size_t q = std::max(from, start); q < end; ++q) {
      if (ap[q] > now + 1.5 * v) {
        last = q;
        low = 0;
      } else if (++low >= 3 && last != SIZE_MAX) {
        break;
      }
    }
    if (last != SIZE_MAX && last + 1 > start && last + 1 < end) return last + 1;
  }
  return std::min(bb + h, end > 0 ? end - 1 : bb);
}

}  // namespace

OptimizedProgram optimizeProgram(const std::string& text, const Simulation& sim,
                                 const std::vector<MoveEngagement>& eng, const FeedTargets& t,
                                 double machineMaxFeed) {
  OptimizedProgram out;
  const gcode::MoveList& moves = sim.moves();
  out.pieceFeeds.resize(moves.size());
  // Lines, kept with their endings.
  std::vector<std::string> lines;
  {
    size_t s = 0;
    while (s < text.size()) {
      const size_t e = text.find('\n', s);
      if (e == std::string::npos) {
        lines.push_back(text.substr(s));
        break;
      }
      lines.push_back(text.substr(s, e - s + 1));
      s = e + 1;
    }
  }
  std::vector<ParsedLine> parsed(lines.size());
  bool split = t.allowSplit;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string body = lines[i];
    if (!body.empty() && body.back() == '\n') body.pop_back();
    parsed[i] = parseLine(body);
    const ParsedLine& p = parsed[i];
    const std::string where = "line " + std::to_string(i + 1);
    for (size_t c = 0; c < body.size(); ++c) {
      if (body[c] == '(') {
        const size_t e = body.find(')', c);
        c = e == std::string::npos ? body.size() : e;
        continue;
      }
      if (body[c] == ';') break;
      if (body[c] == 'o' || body[c] == 'O')
        throw UsageError(
            "optimize does not rewrite programs with subroutines or loops "
            "(o-words) yet (" +
            where + ")");
    }
    if (hasG(p, 20)) throw UsageError("optimize handles mm programs (G21) only (" + where + ")");
    if (hasG(p, 93))
      throw UsageError("optimize does not handle inverse-time feed (G93) (" + where + ")");
    for (const Word& w : p.words)
      if (w.letter == 'M' && (std::abs(w.value - 98) < 1e-9 || std::abs(w.value - 99) < 1e-9))
        throw UsageError("optimize does not rewrite programs with M98/M99 subroutines (" + where +
                         ")");
    if (split) {
      for (double g : {91.0, 92.0, 10.0, 52.0, 41.0, 42.0, 41.1, 42.1})
        if (hasG(p, g)) {
          split = false;
          out.splitDisabled = "the program uses G" + fmtCoord(g) + " (" + where +
                              "): moves keep their length, only feeds change";
        }
    }
  }
  std::map<int, std::vector<size_t>> byLine;
  for (size_t i = 0; i < moves.size(); ++i)
    if (moves[i].line > 0) byLine[moves[i].line].push_back(i);

  const double v = sim.voxel();
  double hiClamp = t.maxFeed;
  if (machineMaxFeed > 0) hiClamp = std::min(hiClamp, machineMaxFeed);
  const double airFeed = std::min(t.airFeed, machineMaxFeed > 0 ? machineMaxFeed : t.airFeed);
  auto clampFeed = [&](double f, const gcode::Move& m, const MoveEngagement& e) {
    f = std::clamp(f, t.minFeed, hiClamp);
    // Plunges, ramps and descending helices: at most as programmed.
    if (e.descent > 1e-9 || m.to[2] < m.from[2] - 1e-9) f = std::min(f, m.feed);
    return std::max(1.0, std::round(f));
  };
  // Decide each move's pieces: (end parameter along the move, feed).
  std::vector<std::vector<std::pair<double, double>>> pieces(moves.size());
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (size_t i = 0; i < moves.size(); ++i) {
    const gcode::Move& m = moves[i];
    if (m.kind == gcode::MoveKind::Rapid || m.fromUnknown || m.inverseTime || m.line <= 0) continue;
    if (size_t(m.line) > parsed.size()) continue;  // not a line of this file
    if (byLine[m.line].size() != 1 || m.from[3] != m.to[3]) continue;
    const ParsedLine& pl = parsed[size_t(m.line - 1)];
    if (pl.complex) continue;
    const MoveEngagement& e = eng[i];
    int fl = 0;
    try {
      fl = flutesFor(sim.cutterFor(m.tool), EngagementParams{t.flutes, 0, {}});
    } catch (const InputError&) {
      continue;
    }
    const double rpm = t.spindleRpm > 0 ? t.spindleRpm : std::abs(m.spindle);
    auto keepIfClose = [&](double f) {
      return std::abs(f - m.feed) <= t.tolerance * m.feed ? m.feed : f;
    };
    if (!e.cuts) {
      const double f = keepIfClose(clampFeed(airFeed, m, e));
      pieces[i] = {{1.0, f}};
      if (f != m.feed) ++out.airMoves;
      continue;
    }
    const double area = e.lengthMm > 0 ? e.volumeMm3 / e.lengthMm : 0;
    const double whole = clampFeed(holdingFeed(t, area, e.hexFactor(), hmFactor(e), fl, rpm), m, e);
    // Splitting: a level straight G1 whose line holds only G0/G1 X Y Z F N words at the move's end.
    bool splittable = split && m.kind == gcode::MoveKind::Feed && m.from[2] == m.to[2] &&
                      e.lengthMm >= 2 * t.minSegmentMm;
    if (splittable) {
      for (const Word& w : pl.words) {
        if (w.letter == 'G' && (w.value == 1 || w.value == 0)) continue;
        if (w.letter == 'N' || w.letter == 'F') continue;
        const int ax = w.letter == 'X' ? 0 : w.letter == 'Y' ? 1 : w.letter == 'Z' ? 2 : -1;
        if (ax < 0 || std::abs(w.value - m.to[ax]) > 1e-9) splittable = false;
      }
    }
    std::vector<std::pair<double, double>> ps;
    if (splittable) {
      const MoveProfile prof = moveProfile(sim, i);
      const size_t nb = prof.area.size();
      const double bl = prof.binLengthMm;
      const int half = std::max(2, int(std::lround(0.25 * t.minSegmentMm / std::max(bl, 1e-9))));
      std::vector<double> F(nb);
      const double airHere = clampFeed(airFeed, m, e);
      for (size_t b = 0; b < nb; ++b) {
        const size_t b0 = b >= size_t(half) ? b - size_t(half) : 0;
        const size_t b1 = std::min(nb, b + size_t(half) + 1);
        double a = 0, ap = 0;
        for (size_t q = b0; q < b1; ++q) {
          a += prof.area[q];
          ap += prof.ap[q];
        }
        a /= double(b1 - b0);
        ap /= double(b1 - b0);
        if (ap <= 0 && a < v * v) {
          F[b] = clampFeed(airFeed, m, e);
          continue;
        }
        const double ae = ap > 0 ? std::min(e.aeMm, a / ap) : e.aeMm;
        const MoveEngagement g = narrowEngagement(e, ae);
        F[b] = clampFeed(holdingFeed(t, a, g.hexFactor(), hmFactor(g), fl, rpm), m, g);
      }
      // Pieces where the feed level changes beyond the tolerance, bounded where the smoothed
      // feed passes the middle between the two levels.
      std::vector<std::pair<size_t, size_t>> seg;
      size_t start = 0, b = 1;
      double ref = F[0];
      const size_t blur = size_t(2 * half + 1);
      while (b < nb) {
        if (std::abs(F[b] - ref) > t.tolerance * std::max(ref, F[b])) {
          const double lvl = F[std::min(nb - 1, b + blur)];
          size_t bb = b;
          while (bb < std::min(nb - 1, b + blur) && std::abs(F[bb] - lvl) >= std::abs(F[bb] - ref))
            ++bb;
          bb = refineBoundary(prof.ap, prof.area, start, bb, std::min(nb, b + 2 * blur), lvl < ref,
                              half, v, ref == airHere, lvl == airHere);
          if (bb > start) {
            seg.push_back({start, bb});
            start = bb;
          }
          ref = lvl;
          b = std::max(bb, b) + 1;
        } else {
          ++b;
        }
      }
      seg.push_back({start, nb});
      const size_t minBins = size_t(std::ceil(t.minSegmentMm / std::max(bl, 1e-9)));
      auto pieceFeed = [&](size_t s0, size_t s1, bool first, bool last) {
        size_t a = first ? s0 : std::min(s1, s0 + size_t(half));
        size_t z = last ? s1 : (s1 >= size_t(half) ? std::max(a, s1 - size_t(half)) : a);
        if (a >= z) {
          a = s0;
          z = s1;
        }
        double f = std::numeric_limits<double>::infinity();
        for (size_t q = a; q < z; ++q) f = std::min(f, F[q]);
        return f;
      };
      // Merge pieces shorter than the minimum into a neighbour, then equal neighbours.
      bool again = true;
      while (again && seg.size() > 1) {
        again = false;
        for (size_t k = 0; k < seg.size(); ++k) {
          if (seg[k].second - seg[k].first >= minBins) continue;
          const size_t other = k == 0 ? 1 : (k + 1 == seg.size() ? k - 1 : k + 1);
          const size_t a = std::min(k, other), z = std::max(k, other);
          seg[a].second = seg[z].second;
          seg.erase(seg.begin() + std::ptrdiff_t(z));
          again = true;
          break;
        }
      }
      std::vector<double> feeds;
      for (size_t k = 0; k < seg.size(); ++k)
        feeds.push_back(pieceFeed(seg[k].first, seg[k].second, k == 0, k + 1 == seg.size()));
      for (size_t k = 0; k + 1 < seg.size();) {
        if (std::abs(feeds[k] - feeds[k + 1]) <= t.tolerance * std::max(feeds[k], feeds[k + 1])) {
          seg[k].second = seg[k + 1].second;
          seg.erase(seg.begin() + std::ptrdiff_t(k + 1));
          feeds[k] = std::min(feeds[k], feeds[k + 1]);
          feeds.erase(feeds.begin() + std::ptrdiff_t(k + 1));
        } else {
          ++k;
        }
      }
      for (size_t k = 0; k < seg.size(); ++k)
        ps.push_back({k + 1 == seg.size() ? 1.0 : double(seg[k].second) / double(nb), feeds[k]});
    }
    if (ps.size() <= 1) ps = {{1.0, whole}};
    std::vector<std::pair<double, double>> kept;
    for (auto [tt, f] : ps) {
      f = keepIfClose(f);
      lo = std::min(lo, f);
      hi = std::max(hi, f);
      if (!kept.empty() && kept.back().second == f)
        kept.back().first = tt;
      else
        kept.push_back({tt, f});
    }
    pieces[i] = kept;
  }
  out.feedLo = std::isfinite(lo) ? lo : 0;
  out.feedHi = hi;

  // Rewrite, tracking the modal F the output program runs with.
  std::string res;
  double outF = kNaN;
  for (size_t li = 0; li < lines.size(); ++li) {
    std::string line = lines[li];
    const ParsedLine& pl = parsed[li];
    const int lineNo = int(li) + 1;
    const auto it = byLine.find(lineNo);
    const Word* fw = findWord(pl, 'F');
    std::string eol;
    if (!line.empty() && line.back() == '\n') {
      eol = "\n";
      line.pop_back();
      if (!line.empty() && line.back() == '\r') {
        eol = "\r\n";
        line.pop_back();
      }
    }
    auto setFeed = [&](std::string& s, double f) {
      if (fw) {
        if (fw->value != f) s.replace(fw->numBegin, fw->numEnd - fw->numBegin, fmtFeed(f));
      } else if (!(outF == f)) {
        std::string ins = (pl.codeEnd > 0 && s[pl.codeEnd - 1] != ' ' ? " F" : "F") + fmtFeed(f);
        s.insert(pl.codeEnd, ins);
      }
      outF = f;
    };
    if (it == byLine.end()) {
      if (fw) outF = pl.complex ? kNaN : fw->value;
      res += line + eol;
      continue;
    }
    const std::vector<size_t>& ms = it->second;
    const size_t mi = ms.front();
    const gcode::Move& m = moves[mi];
    if (ms.size() == 1 && !pieces[mi].empty()) {
      const auto& ps = pieces[mi];
      const std::string original = line;
      for (size_t k = 0; k + 1 < ps.size(); ++k) {
        const double tt = ps[k].first;
        const Vec4d p = m.from + tt * (m.to - m.from);
        std::string piece =
            "G1 X" + fmtCoord(p[0]) + " Y" + fmtCoord(p[1]) + " Z" + fmtCoord(m.to[2]);
        if (!(outF == ps[k].second)) piece += " F" + fmtFeed(ps[k].second);
        outF = ps[k].second;
        res += piece + eol;
        ++out.piecesAdded;
      }
      if (ps.size() > 1) ++out.movesSplit;
      setFeed(line, ps.back().second);
      out.pieceFeeds[mi].clear();
      for (const auto& pp : ps) out.pieceFeeds[mi].push_back(pp.second);
      if (line != original || ps.size() > 1) ++out.linesChanged;
      res += line + eol;
      continue;
    }
    // Unchanged moves: the output's modal F must still be the programmed one.
    bool feedMove = false;
    for (size_t k : ms)
      if (moves[k].kind != gcode::MoveKind::Rapid) feedMove = true;
    if (fw) {
      outF = pl.complex ? kNaN : fw->value;
    } else if (feedMove && !(outF == m.feed) && m.feed > 0) {
      const std::string original = line;
      setFeed(line, m.feed);
      if (line != original) ++out.linesChanged;
    }
    for (size_t k : ms) out.pieceFeeds[k] = {moves[k].feed};
    res += line + eol;
  }
  out.changed = res != text;
  out.text = out.changed ? res : text;
  return out;
}

size_t differingVoxels(const Stock& a, const Stock& b) {
  const StockSpec& sa = a.spec();
  const StockSpec& sb = b.spec();
  if (sa.dims != sb.dims || sa.voxel != sb.voxel || sa.origin != sb.origin)
    return std::numeric_limits<size_t>::max();
  const Vec3i bd = a.brickDims();
  size_t diff = 0;
  const int kB = detail::kB;
  for (int bk = 0; bk < bd.z(); ++bk)
    for (int bj = 0; bj < bd.y(); ++bj)
      for (int bi = 0; bi < bd.x(); ++bi) {
        const int br = a.brickIndex(bi, bj, bk);
        const uint32_t ta = a.table()[size_t(br)], tb = b.table()[size_t(br)];
        if (ta == tb && ta < 2) continue;
        for (int lk = 0; lk < kB; ++lk)
          for (int lj = 0; lj < kB; ++lj)
            for (int lq = 0; lq < kB; ++lq) {
              const int i = bi * kB + lq, j = bj * kB + lj, k = bk * kB + lk;
              if (i >= sa.dims.x() || j >= sa.dims.y() || k >= sa.dims.z()) continue;
              if (a.get(i, j, k) != b.get(i, j, k)) ++diff;
            }
      }
  return diff;
}

int firstGeometryMismatch(const gcode::MoveList& before, const gcode::MoveList& after, double tol) {
  size_t j = 0;
  for (const gcode::Move& o : before) {
    if (j >= after.size()) return o.line > 0 ? o.line : -1;
    const gcode::Move& f = after[j];
    if (f.kind != o.kind || (f.from - o.from).norm() > tol) return o.line > 0 ? o.line : -1;
    if (o.kind == gcode::MoveKind::Arc) {
      if ((f.to - o.to).norm() > tol || (f.center - o.center).norm() > tol || f.plane != o.plane ||
          f.cw != o.cw || f.turns != o.turns)
        return o.line > 0 ? o.line : -1;
      ++j;
      continue;
    }
    const Vec4d d = o.to - o.from;
    const double len2 = d.squaredNorm();
    double reached = 0;
    while (true) {
      if (j >= after.size()) return o.line > 0 ? o.line : -1;
      const gcode::Move& p = after[j];
      if (p.kind != o.kind) return o.line > 0 ? o.line : -1;
      // The piece's end on the original segment, not going back.
      const double tt = len2 > 0 ? (p.to - o.from).dot(d) / len2 : 1.0;
      const Vec4d foot = o.from + std::clamp(tt, 0.0, 1.0) * d;
      if ((p.to - foot).norm() > tol || tt < reached - 1e-12) return o.line > 0 ? o.line : -1;
      reached = tt;
      ++j;
      if ((p.to - o.to).norm() <= tol) break;
    }
  }
  return j == after.size() ? 0 : -1;
}

nlohmann::json runOptimizeJob(const OptimizeJobOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (!(o.voxel > 0)) throw UsageError("--voxel must be > 0");
  if (o.outDir.empty()) throw UsageError("--out is required");
  // The targets and clamps, checked before anything runs.
  FeedTargets t;
  t.chipLoadMm = o.chipLoadMm;
  t.mrrMm3Min = o.mrrMm3Min;
  if (o.chipLoadMm < 0) throw UsageError("--chip-load must be > 0 (mm per tooth)");
  if (o.mrrMm3Min < 0) throw UsageError("--mrr must be > 0 (mm³/min)");
  if (o.chipLoadMm > 0 && o.mrrMm3Min > 0)
    throw UsageError("give one target: --chip-load or --mrr (not both)");
  if (!o.material.empty()) t.material = loadMaterial(o.material);
  if (!(o.chipLoadMm > 0) && !(o.mrrMm3Min > 0)) {
    if (!t.material)
      throw UsageError("optimize needs a target: --chip-load MM, --mrr MM3_MIN or --material MAT");
    if (!(t.material->chipLoadMm > 0))
      throw UsageError("material '" + t.material->name +
                       "' gives no \"chip_load_mm\": add --chip-load or --mrr");
  }
  for (const auto& [v, name] :
       {std::pair{o.minFeed, "--min-feed"}, {o.maxFeed, "--max-feed"}, {o.airFeed, "--air-feed"}})
    if (v < 0) throw UsageError(std::string(name) + " must be > 0 (mm/min)");
  if (o.minFeed > 0 && o.maxFeed > 0 && o.minFeed > o.maxFeed)
    throw UsageError("--min-feed " + fmtFeed(o.minFeed) + " is above --max-feed " +
                     fmtFeed(o.maxFeed));
  if (!(o.minSegmentMm > 0)) throw UsageError("--min-segment must be > 0 (mm)");
  if (!(o.tolerance > 0 && o.tolerance < 1)) throw UsageError("--tolerance must be in (0, 1)");
  if (o.flutes < 0) throw UsageError("--flutes must be > 0");
  if (o.spindleRpm < 0) throw UsageError("--spindle must be > 0 (rpm)");
  checkOutputDirPath(o.outDir, "--out");
  {
    std::error_code ec;
    const auto out =
        std::filesystem::weakly_canonical(std::filesystem::path(o.outDir) / "optimized.ngc", ec);
    const auto in = std::filesystem::weakly_canonical(o.gcodePath, ec);
    if (!ec && out == in)
      throw UsageError("--out would overwrite the original program " + o.gcodePath);
  }
  std::string text;
  {
    std::ifstream f(o.gcodePath, std::ios::binary);
    if (!f) throw InputError("cannot read the program", o.gcodePath);
    std::stringstream ss;
    ss << f.rdbuf();
    text = ss.str();
  }
  t.flutes = o.flutes;
  t.spindleRpm = o.spindleRpm;
  t.minSegmentMm = o.minSegmentMm;
  t.tolerance = o.tolerance;

  EngagementParams ep{o.flutes, o.spindleRpm, t.material};
  SimulationRun before = runSimulation(o.gcodePath, o.unitsIn, o.tools, o.blank, o.voxel, o.backend,
                                       o.progress, o.program, {}, true);
  const gcode::MoveList& moves = before.sim->moves();
  const std::vector<MoveEngagement> engBefore = computeEngagement(*before.sim, ep);
  // Flutes and spindle speed where the target needs them: on every move that cuts.
  const bool needChip = t.chipLoadMm > 0 || (!(t.mrrMm3Min > 0) && t.material);
  double progMax = 0;
  for (size_t i = 0; i < moves.size(); ++i) {
    const gcode::Move& m = moves[i];
    if (m.kind == gcode::MoveKind::Rapid || m.fromUnknown) continue;
    progMax = std::max(progMax, m.feed);
    if (!engBefore[i].cuts) continue;
    if (!needChip && !(t.material && t.material->maxPowerKw > 0)) continue;
    const Cutter& c = before.sim->cutterFor(m.tool);
    if (flutesFor(c, ep) <= 0)
      throw UsageError("the tool of line " + std::to_string(m.line) + " (" + c.describe() +
                       ") has zero flutes / no flute count: give --flutes N or a JSON tool with "
                       "\"flutes\"");
    if (!(o.spindleRpm > 0) && !(std::abs(m.spindle) > 0))
      throw UsageError("no spindle speed in the program at line " + std::to_string(m.line) +
                       " and none given (--spindle RPM)");
  }
  const double machineMax =
      before.sim && o.program.machine ? o.program.machine->limits.maxFeed : 0.0;
  t.maxFeed = o.maxFeed > 0 ? o.maxFeed : (machineMax > 0 ? machineMax : 4 * progMax);
  t.minFeed = o.minFeed > 0 ? o.minFeed : 1.0;
  if (t.minFeed > t.maxFeed)
    throw UsageError("--min-feed " + fmtFeed(t.minFeed) + " is above the max feed " +
                     fmtFeed(t.maxFeed));
  t.airFeed = o.airFeed > 0 ? o.airFeed : t.maxFeed;

  OptimizedProgram opt = optimizeProgram(text, *before.sim, engBefore, t, machineMax);
  if (opt.changed) {
    // Header comments after a leading '%' line.
    std::string head;
    auto add = [&](const std::string& s) { head += "(" + s + ")\n"; };
    std::string target;
    if (t.chipLoadMm > 0)
      target = "chip load " + fmt3(t.chipLoadMm) + " mm/tooth";
    else if (t.mrrMm3Min > 0)
      target = "MRR " + fmt3(t.mrrMm3Min) + " mm3/min";
    else
      target = "chip load " + fmt3(t.material->chipLoadMm) + " mm/tooth";
    if (t.material) {
      target += ", material " + t.material->name + " kc1.1 " + fmt3(t.material->kc11) + " mc " +
                fmt3(t.material->mc);
      if (t.material->maxPowerKw > 0)
        target += ", power <= " + fmt3(t.material->maxPowerKw) + " kW";
    }
    add("voxcam optimize: feeds hold " + target);
    add("voxcam optimize: feeds " + fmtFeed(t.minFeed) + ".." + fmtFeed(t.maxFeed) +
        " mm/min, air " + fmtFeed(t.airFeed) + " mm/min, min segment " + fmt3(t.minSegmentMm) +
        " mm, tolerance " + fmt3(100 * t.tolerance) + " %");
    add("voxcam optimize: only F words changed and " + std::to_string(opt.movesSplit) +
        " lines split; source " + std::filesystem::path(o.gcodePath).filename().string());
    // After a leading '%' line and the program's own header comments (tool and stock comments
    // stay where readers of headers look for them).
    size_t at = 0;
    while (at < opt.text.size()) {
      size_t nl = opt.text.find('\n', at);
      if (nl == std::string::npos) nl = opt.text.size();
      std::string l = opt.text.substr(at, nl - at);
      while (!l.empty() && (l.back() == '\r' || l.back() == ' ' || l.back() == '\t')) l.pop_back();
      const bool header = (at == 0 && l == "%") || (!l.empty() && l.front() == '(' &&
                                                    l.back() == ')' && l.find(')') == l.size() - 1);
      if (!header) break;
      at = std::min(opt.text.size(), nl + 1);
    }
    opt.text.insert(at, head);
  }

  // Proof: the optimised program simulated again.
  ensureOutputDir(o.outDir, "--out folder");
  const std::string dir = o.outDir + "/";
  const std::string tmp = dir + ".optimized.ngc.part";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << opt.text;
    if (!f) throw InputError("cannot write", tmp);
  }
  nlohmann::json proof;
  SimulationRun after;
  try {
    after = runSimulation(tmp, o.unitsIn, o.tools, o.blank, o.voxel, o.backend, o.progress,
                          o.program, {}, true);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  const size_t diff = differingVoxels(*before.stock, *after.stock);
  const int geo = firstGeometryMismatch(moves, after.sim->moves());
  proof["stock_identical"] = diff == 0;
  proof["differing_voxels"] = diff;
  proof["geometry_identical"] = geo == 0;
  if (geo != 0) proof["geometry_mismatch_line"] = geo;
  proof["moves_before"] = moves.size();
  proof["moves_after"] = after.sim->moves().size();
  const bool pass = diff == 0 && geo == 0;

  const std::vector<MoveEngagement> engAfter = computeEngagement(*after.sim, ep);
  auto peaks = [](const gcode::MoveList& ms, const std::vector<MoveEngagement>& e) {
    double hex = 0, p = 0;
    for (size_t i = 0; i < ms.size() && i < e.size(); ++i) {
      if (!e[i].cuts) continue;
      hex = std::max(hex, e[i].hexMm);
      p = std::max(p, e[i].powerKw);
    }
    return std::pair{hex, p};
  };
  const auto [hexB, powB] = peaks(moves, engBefore);
  const auto [hexA, powA] = peaks(after.sim->moves(), engAfter);

  nlohmann::json fo;
  nlohmann::json target = nlohmann::json::object();
  if (t.chipLoadMm > 0) target["chip_load_mm"] = t.chipLoadMm;
  if (t.mrrMm3Min > 0) target["mrr_mm3_min"] = t.mrrMm3Min;
  if (t.material) {
    target["material"] = {{"name", t.material->name},
                          {"kc1_1", t.material->kc11},
                          {"mc", t.material->mc},
                          {"chip_load_mm", t.material->chipLoadMm},
                          {"max_power_kw", t.material->maxPowerKw}};
    if (!(t.chipLoadMm > 0) && !(t.mrrMm3Min > 0)) target["chip_load_mm"] = t.material->chipLoadMm;
  }
  fo["target"] = target;
  fo["min_feed"] = t.minFeed;
  fo["max_feed"] = t.maxFeed;
  fo["air_feed"] = t.airFeed;
  fo["min_segment_mm"] = t.minSegmentMm;
  fo["tolerance"] = t.tolerance;
  fo["unchanged"] = !opt.changed;
  fo["lines_changed"] = opt.linesChanged;
  fo["moves_split"] = opt.movesSplit;
  fo["pieces_added"] = opt.piecesAdded;
  fo["air_moves"] = opt.airMoves;
  fo["feed_range"] = {opt.feedLo, opt.feedHi};
  if (!opt.splitDisabled.empty()) fo["split_disabled"] = opt.splitDisabled;
  const double ctB = before.cycleTime.total_s, ctA = after.cycleTime.total_s;
  fo["cycle_time_s"] = {{"before", ctB},
                        {"after", ctA},
                        {"saving_s", ctB - ctA},
                        {"saving_pct", ctB > 0 ? 100 * (ctB - ctA) / ctB : 0.0}};
  nlohmann::json perTool = nlohmann::json::object();
  for (const auto& [n, s] : before.cycleTime.perTool_s) perTool[toolKey(n)]["before"] = s;
  for (const auto& [n, s] : after.cycleTime.perTool_s) perTool[toolKey(n)]["after"] = s;
  fo["per_tool_s"] = perTool;
  fo["peak_hex_mm"] = {{"before", hexB}, {"after", hexA}};
  if (t.material) fo["peak_power_kw"] = {{"before", powB}, {"after", powA}};
  fo["proof"] = proof;
  // The chart's series along the program (report): time (s, at the programmed feeds, no
  // acceleration), feed, max chip thickness and engagement angle of each feed move.
  auto series = [](const gcode::MoveList& ms, const std::vector<MoveEngagement>& e) {
    nlohmann::json s = nlohmann::json::array();
    double tt = 0;
    std::vector<std::array<double, 4>> pts;
    for (size_t i = 0; i < ms.size() && i < e.size(); ++i) {
      const gcode::Move& m = ms[i];
      if (m.fromUnknown) continue;
      const double dt = m.kind == gcode::MoveKind::Rapid ? 0 : moveTime(m, m.feed);
      if (m.kind == gcode::MoveKind::Rapid) continue;
      pts.push_back({tt, m.feed, e[i].hexMm, e[i].angleRad * 180 / 3.14159265358979323846});
      tt += dt;
      pts.push_back({tt, m.feed, e[i].hexMm, e[i].angleRad * 180 / 3.14159265358979323846});
    }
    const size_t step = std::max<size_t>(1, pts.size() / 1200);
    for (size_t i = 0; i < pts.size(); i += step) {
      // the bucket's peak chip thickness, so short peaks stay visible
      std::array<double, 4> p = pts[i];
      for (size_t k = i; k < std::min(pts.size(), i + step); ++k)
        if (pts[k][2] > p[2]) p = {pts[i][0], pts[k][1], pts[k][2], pts[k][3]};
      s.push_back({p[0], p[1], p[2], p[3]});
    }
    return s;
  };
  fo["chart"] = {{"columns", {"time_s", "feed", "hex_mm", "angle_deg"}},
                 {"before", series(moves, engBefore)},
                 {"after", series(after.sim->moves(), engAfter)}};

  nlohmann::json m = simulationMetrics(before, o.voxel);
  m["feed_optimization"] = fo;
  m["engagement"] = {{"per_tool", engagementSummary(moves, engBefore, t.material.has_value())}};
  m["verdict"] = pass ? "pass" : "fail";
  m["checks"] = nlohmann::json::array(
      {{{"name", "stock_identical"}, {"limit", 0}, {"value", diff}, {"pass", diff == 0}},
       {{"name", "geometry_identical"}, {"limit", 0}, {"value", geo}, {"pass", geo == 0}}});
  m["timing_s"]["optimize"] = std::chrono::duration<double>(Clock::now() - t0).count();
  m["optimized_program"] = "optimized.ngc";
  std::error_code ec;
  std::filesystem::rename(tmp, dir + "optimized.ngc", ec);
  if (ec) throw InputError("cannot rename " + tmp + ": " + ec.message(), dir + "optimized.ngc");
  writeJsonFile(dir + "metrics.json", m);
  return m;
}

}  // namespace voxcam::simulator
