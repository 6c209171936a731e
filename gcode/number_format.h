#pragma once
// Fixed-point numbers for G-code words: `dec` decimals, correctly rounded (the digits of printf's
// "%.*f"), trailing zeros dropped, never "-0"; Fanuc keeps the point ("10.") because a Fanuc
// control reads a number without one in least increments (10 = 0.010 mm).
#include <cstddef>
#include <cstdint>
#include <string>

namespace voxcam::gcode {

// Longest text formatNumber writes (a number of 1e308 with 9 decimals and a sign).
inline constexpr size_t kNumberBuffer = 400;

// Writes the number into buf (at least kNumberBuffer bytes), returns its length. An integer fast
// path (v · 10^dec rounded, which is the correct rounding whenever v · 10^dec is not within 1e-6
// of a half) serves posting's millions of coordinates; ties, near-ties and huge values go through
// std::to_chars, so the text is the same as formatNumberReference's for every input.
size_t formatNumber(char* buf, double v, int dec, bool keepPoint);
std::string formatNumber(double v, int dec, bool keepPoint);
// The rounded integer v · 10^dec whose digits the fast path writes, or false where the fast path
// does not apply (ties and near-ties, |v · 10^dec| ≥ 1e15, non-finite v, dec outside 0..9). For a
// fixed dec and keepPoint the text is a function of the key alone and no two keys share a text
// (0 stands for every zero, "-0" included), so keys compare texts without writing them.
bool numberKey(double v, int dec, int64_t& key);
// Whether formatNumber(a, dec, keepPoint) == formatNumber(b, dec, keepPoint): keys where both
// have one, else the texts.
bool sameNumberText(double a, double b, int dec, bool keepPoint);
// std::to_chars(fixed, dec) with the same trimming: the reference the fast path is tested against.
std::string formatNumberReference(double v, int dec, bool keepPoint);

}  // namespace voxcam::gcode
