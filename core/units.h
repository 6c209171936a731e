#pragma once
// Units and strict number parsing for the command-line value strings (TOOL, BLANK, …).
// Inside voxcam everything is millimetres and degrees; inch values are converted on input.
#include <string>
#include <string_view>

namespace voxcam {

constexpr double kMmPerInch = 25.4;

// A length in millimetres: `value` as given when !inch, value·25.4 when inch.
constexpr double toMm(double value, bool inch) { return inch ? value * kMmPerInch : value; }

// Parses the whole of `text` as one finite decimal number ("6", "-1.5", "2e-3", "+4"); no
// surrounding spaces, no trailing characters, no inf/nan, no hex. Throws InputError
// "<what> 'text' is not a number" (or "… is empty", "… is not finite").
double parseNumber(std::string_view text, const std::string& what);

// Short decimal form for messages and describe() (%g, 6 significant digits): 3 -> "3",
// 0.1 -> "0.1", 28.63625… -> "28.6363".
std::string formatNumber(double value);

}  // namespace voxcam
