// Numbers in the text of outside files (CSV cells, XMP values) and in messages about them.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

namespace sar::geo {

/// A plain decimal number, all of `text`: an optional sign, digits, a point, an exponent.
/// Nothing for anything else (spaces, hexadecimal, a trailing word); "inf" and "nan" come back
/// as such for the caller to refuse.
[[nodiscard]] inline std::optional<double> parse_decimal(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);  // DJI writes "+51.366"
  if (text.empty() || text.front() == '+') return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v, std::chars_format::general);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

/// A number as a message shows it: six significant digits ("1e+300", not 300 digits).
[[nodiscard]] inline std::string format_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

}  // namespace sar::geo
