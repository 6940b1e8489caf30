// The project's small error vocabulary. Every layer throws these; the executive maps them to exit
// codes (InputError -> 2) and to per-frame "dropped" counts (RuntimeFault).
#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace sar {

/// Bad input from outside (a file, a key, a value, a pose). The message names the file, key or
/// field and the reason, so an operator can fix it without reading code.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The world went wrong at run time (a sensor fault, a failing plugin call): recoverable, the
/// mission goes on and counts it.
class RuntimeFault : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The code is wrong (a broken invariant). Never caught to keep going.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// `text` as a message may show it: non-printable bytes as '?', cut at 64 characters ("...").
/// For a user's string (an id, a type name) that may be anything.
inline std::string shown_in_message(const std::string& text) {
  std::string shown;
  for (unsigned char c : text.substr(0, 64)) shown += std::isprint(c) ? static_cast<char>(c) : '?';
  return text.size() > 64 ? shown + "..." : shown;
}

/// Throws InputError naming `what` unless `id` can name a vehicle and its files (the onboard map,
/// a recording's folder, a plan): 1-63 letters, digits, '-', '_' or '.', not starting with '.'.
/// Every reader of a vehicle id (missions, vehicles.json, flights, --vehicle) holds it to this.
inline void check_vehicle_id(const std::string& id, const std::string& what) {
  const bool ok = !id.empty() && id.size() <= 63 && id.front() != '.' &&
                  std::all_of(id.begin(), id.end(), [](unsigned char c) { return std::isalnum(c) || c == '-' || c == '_' || c == '.'; });
  if (ok) return;
  throw InputError(what + ": '" + shown_in_message(id) +
                   "' is not a vehicle id (1-63 letters, digits, '-', '_', '.', not starting with '.')");
}

/// Throws InputError "<what><file>: <reason>" unless `file` is a regular file: no such file, a
/// folder, or a device, pipe or socket (/dev/zero would read for ever). Every reader of a named
/// file asks this first, so each says the same thing.
inline void require_regular_file(const std::filesystem::path& file, const std::string& what = "") {
  std::error_code ec;
  const auto status = std::filesystem::status(file, ec);
  if (!ec && std::filesystem::is_regular_file(status)) return;
  const std::string reason = ec && ec != std::errc::no_such_file_or_directory ? ec.message()
                             : !std::filesystem::exists(status)               ? "no such file"
                             : std::filesystem::is_directory(status)          ? "is a directory, not a file"
                                                                              : "not a regular file";
  throw InputError(what + file.string() + ": " + reason);
}

}  // namespace sar
