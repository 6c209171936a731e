#include "gcode/number_format.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace voxcam::gcode {

namespace {

constexpr double kPow10[10] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};

// The trimming rules on to_chars' text (in place): trailing zeros and, unless keepPoint, the
// point go; an integer gets a point when keepPoint; "-0" in any form becomes "0".
size_t trim(char* s, size_t n, bool keepPoint) {
  if (std::memchr(s, '.', n)) {
    while (n > 0 && s[n - 1] == '0') --n;
    if (!keepPoint && n > 0 && s[n - 1] == '.') --n;
  } else if (keepPoint) {
    s[n++] = '.';
  }
  auto is = [&](const char* t) { return n == std::strlen(t) && std::memcmp(s, t, n) == 0; };
  if (is("-0") || is("-0.") || is("-.")) {
    std::memmove(s, s + 1, n - 1);
    --n;
  }
  if (n == 0 || is(".")) {
    if (keepPoint) {
      std::memcpy(s, "0.", 2);
      n = 2;
    } else {
      s[0] = '0';
      n = 1;
    }
  }
  return n;
}

size_t reference(char* buf, double v, int dec, bool keepPoint) {
  const auto r = std::to_chars(buf, buf + kNumberBuffer - 2, v, std::chars_format::fixed, dec);
  const size_t n = r.ec == std::errc() ? size_t(r.ptr - buf) : 0;
  return trim(buf, n, keepPoint);
}

}  // namespace

bool numberKey(double v, int dec, int64_t& key) {
  if (dec < 0 || dec > 9 || !std::isfinite(v)) return false;
  const double p = v * kPow10[dec];
  // |p| < 2^53 / 8: the product's rounding error (≤ |p|·2^-53) stays far below the 1e-6 margin.
  if (!(std::abs(p) < 1e15)) return false;
  // floor by truncation (std::floor is a libm call on the x86-64 baseline, without SSE4.1).
  int64_t fl = int64_t(p);
  if (double(fl) > p) --fl;
  const double fr = p - double(fl);  // exact: |p| < 2^50
  if (std::abs(fr - 0.5) < 1e-6) return false;  // a tie or near it: to_chars decides
  key = fl + (fr > 0.5 ? 1 : 0);
  return true;
}

bool sameNumberText(double a, double b, int dec, bool keepPoint) {
  int64_t ka = 0, kb = 0;
  if (numberKey(a, dec, ka) && numberKey(b, dec, kb)) return ka == kb;
  char ta[kNumberBuffer], tb[kNumberBuffer];
  const size_t na = formatNumber(ta, a, dec, keepPoint), nb = formatNumber(tb, b, dec, keepPoint);
  return na == nb && std::memcmp(ta, tb, na) == 0;
}

size_t formatNumber(char* buf, double v, int dec, bool keepPoint) {
  int64_t r = 0;
  if (!numberKey(v, dec, r)) return reference(buf, v, dec, keepPoint);
  if (r == 0) return trim(buf, 0, keepPoint);  // "0" / "0." (a negative zero included)
  // The digits of |r| least significant first (divisions by the constant 10 only), padded so
  // that the integer part has at least one digit; the point goes `dec` digits from the right.
  uint64_t a = uint64_t(r < 0 ? -r : r);
  // Two digits per division (a table of "00".."99"): posting and `gcode moves` write millions.
  static constexpr char kPairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  char d[32];
  int k = 0;
  while (a >= 100) {
    const unsigned q = unsigned(a % 100);
    a /= 100;
    d[k++] = kPairs[2 * q + 1];
    d[k++] = kPairs[2 * q];
  }
  if (a >= 10) {
    d[k++] = kPairs[2 * a + 1];
    d[k++] = kPairs[2 * a];
  } else {
    d[k++] = char('0' + a);
  }
  while (k < dec + 1) d[k++] = '0';
  int fz = 0;  // trailing zeros of the fraction
  while (fz < dec && d[fz] == '0') ++fz;
  char* o = buf;
  if (r < 0) *o++ = '-';
  for (int q = k - 1; q >= dec; --q) *o++ = d[q];
  if (fz < dec) {
    *o++ = '.';
    for (int q = dec - 1; q >= fz; --q) *o++ = d[q];
  } else if (keepPoint) {
    *o++ = '.';
  }
  return size_t(o - buf);
}

std::string formatNumber(double v, int dec, bool keepPoint) {
  char buf[kNumberBuffer];
  return std::string(buf, formatNumber(buf, v, dec, keepPoint));
}

std::string formatNumberReference(double v, int dec, bool keepPoint) {
  char buf[kNumberBuffer];
  return std::string(buf, reference(buf, v, dec, keepPoint));
}

}  // namespace voxcam::gcode
