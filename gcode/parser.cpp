#include "gcode/parser.h"

#include <cmath>
#include <cstdio>

#include "core/errors.h"

namespace voxcam::gcode {

int gCodeGroup(int c) {
  switch (c) {
    case 40: case 100: case 280: case 281: case 300: case 301: case 520: case 530: case 920:
    case 921: case 922: case 923:
      return kGNonModal;
    case 0: case 10: case 20: case 30: case 330: case 331: case 382: case 383: case 384:
    case 385: case 730: case 760: case 800: case 810: case 820: case 830: case 840: case 850:
    case 860: case 870: case 880: case 890: case 50: case 51: case 52: case 53:
    case 700: case 710: case 711: case 712: case 720: case 721: case 722:  // lathe cycles
      return kGMotion;
    case 170: case 180: case 190: case 171: case 181: case 191: return kGPlane;
    case 900: case 910: return kGDistance;
    case 901: case 911: return kGArcDistance;
    case 930: case 940: case 950: return kGFeedMode;
    case 200: case 210: return kGUnits;
    case 400: case 410: case 420: case 411: case 421: return kGCutterComp;
    case 430: case 431: case 432: case 490: return kGToolLength;
    case 980: case 990: return kGRetract;
    case 540: case 550: case 560: case 570: case 580: case 590: case 591: case 592: case 593:
      return kGCoordSys;
    case 610: case 611: case 640: return kGPathControl;
    case 960: case 970: return kGSpindleMode;
    case 70: case 80: return kGLatheDiameter;
    default: return -1;
  }
}

int mCodeGroup(int c) {
  switch (c) {
    case 0: case 1: case 2: case 30: case 60: return kMStop;
    case 6: case 61: return kMToolChange;
    case 3: case 4: case 5: case 19: return kMSpindle;
    case 7: case 8: case 9: return kMCoolant;
    case 48: case 49: case 50: case 51: case 52: case 53: return kMOverride;
    case 62: case 63: case 64: case 65: case 66: case 67: case 68: case 70: case 71: case 72:
    case 73:
      return kMOther;
    default: return (c >= 100 && c <= 199) ? kMUser : -1;
  }
}

std::string gCodeName(int code10) {
  char buf[24];
  if (code10 % 10) std::snprintf(buf, sizeof buf, "G%d.%d", code10 / 10, code10 % 10);
  else std::snprintf(buf, sizeof buf, "G%d", code10 / 10);
  return buf;
}

bool Block::empty() const {
  if (has || !assigns.empty() || oword.present || !unknownM.empty()) return false;
  for (int v : g)
    if (v != kNoCode) return false;
  for (int v : m)
    if (v != kNoCode) return false;
  return true;
}

void Parser::parse(const LexedLine& lexed, const std::string& file, int line,
                   ParameterSource& params, Block& b) {
  b.line = line;
  b.blockDelete = lexed.blockDelete;
  b.percent = lexed.percent;
  b.has = 0;
  b.g.fill(kNoCode);
  b.m.fill(kNoCode);
  b.mistAndFlood = false;
  b.unknownM.clear();
  b.assigns.clear();
  b.oword.present = false;
  b.comments = &lexed.comments;
  const auto& t = lexed.tokens;
  ExpressionReader reader(t, params, file, line);
  auto fail = [&](const std::string& msg, int col) {
    throw InputError(msg, SourceLocation{file, line, col});
  };
  size_t pos = 0;
  const size_t n = t.size();
  // N word first (ignored: line numbers come from the file).
  if (pos < n && t[pos].kind == TokenKind::Word && t[pos].code == 'N') {
    ++pos;
    if (pos < n && t[pos].kind == TokenKind::Number) ++pos;
    else fail("bad N word", t[pos - 1].col);
  }
  if (pos < n && t[pos].kind == TokenKind::Word && t[pos].code == 'O') {
    OWord& o = b.oword;
    o.present = true;
    o.col = t[pos].col;
    o.args.clear();
    o.hasValue = false;
    ++pos;
    if (pos < n && t[pos].kind == TokenKind::Name) {
      o.label.assign(t[pos].text);
    } else if (pos < n && t[pos].kind == TokenKind::Number) {
      double v = t[pos].value;
      o.label = std::to_string((long long)std::llround(v));
    } else {
      fail("bad O word: expected a number or <name>", o.col);
    }
    ++pos;
    if (pos >= n || t[pos].kind != TokenKind::Keyword) {
      // A bare "O1234" program number (Fanuc) : no keyword.
      o.keyword = OKeyword::Sub;
      o.present = false;
      b.has |= 1u << ('O' - 'A');
      b.col['O' - 'A'] = o.col;
      if (pos < n) fail("O word without sub/call/if/while/... keyword", o.col);
      return;
    }
    o.keyword = OKeyword(t[pos].code);
    ++pos;
    if (o.keyword == OKeyword::Call) {
      while (pos < n) {
        if (t[pos].kind != TokenKind::LBracket) fail("call arguments must be [expressions]", t[pos].col);
        o.args.push_back(reader.readBracketed(pos));
      }
    } else if (pos < n) {
      if (t[pos].kind != TokenKind::LBracket) fail("expected [expression] after O-word keyword", t[pos].col);
      o.value = reader.readBracketed(pos);
      o.hasValue = true;
      if (pos < n) fail("unexpected text after O-word expression", t[pos].col);
    }
    return;
  }
  while (pos < n) {
    const Token& tk = t[pos];
    if (tk.kind == TokenKind::Hash) {
      ++pos;
      ParamAssign a;
      a.col = tk.col;
      std::string_view name;
      if (reader.readParameterRef(pos, a.index, name)) a.name.assign(name);
      if (pos >= n || t[pos].kind != TokenKind::Equals)
        fail("equal sign missing in parameter setting", pos < n ? t[pos].col : tk.col);
      ++pos;
      a.value = reader.readValue(pos);
      b.assigns.push_back(std::move(a));
      continue;
    }
    if (tk.kind != TokenKind::Word) fail("expected a word letter", tk.col);
    const char letter = char(tk.code);
    ++pos;
    const double v = reader.readValue(pos);
    if (letter == 'G') {
      double c10 = v * 10.0;
      long long code = std::llround(c10);
      if (std::fabs(c10 - double(code)) > 1e-4 || code < 0)
        fail("unknown G code " + gCodeName(int(code)) + " used", tk.col);
      int grp = gCodeGroup(int(code));
      if (grp < 0) fail("unknown G code " + gCodeName(int(code)) + " used", tk.col);
      if (b.g[size_t(grp)] != kNoCode)
        fail(gCodeName(b.g[size_t(grp)]) + " and " + gCodeName(int(code)) +
                 " are both in modal group " + std::to_string(grp),
             tk.col);
      b.g[size_t(grp)] = int(code);
      b.gCol[size_t(grp)] = tk.col;
      continue;
    }
    if (letter == 'M') {
      long long code = std::llround(v);
      if (std::fabs(v - double(code)) > 1e-6 || code < 0)
        fail("bad M code", tk.col);
      int grp = mCodeGroup(int(code));
      if (grp < 0) {
        b.unknownM.emplace_back(int(code), tk.col);
        continue;
      }
      int& slot = b.m[size_t(grp)];
      if (slot != kNoCode) {
        if (grp == kMCoolant && ((slot == 7 && code == 8) || (slot == 8 && code == 7))) {
          b.mistAndFlood = true;
          continue;
        }
        fail("M" + std::to_string(slot) + " and M" + std::to_string(code) +
                 " are both in modal group " + std::to_string(grp),
             tk.col);
      }
      slot = int(code);
      b.mCol[size_t(grp)] = tk.col;
      continue;
    }
    const uint32_t bit = 1u << (letter - 'A');
    if (b.has & bit) fail(std::string("multiple ") + letter + " words on one line", tk.col);
    b.has |= bit;
    b.value[size_t(letter - 'A')] = v;
    b.col[size_t(letter - 'A')] = tk.col;
  }
}

}  // namespace voxcam::gcode
