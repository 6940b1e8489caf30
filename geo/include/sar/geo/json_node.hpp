// A validating JSON reader for the project's own files (worlds, missions): typed getters with
// ranges, a check that no key is unknown, and every error naming the key path.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sar/geo/error.hpp"
#include "sar/geo/numbers.hpp"

namespace sar::geo {

/// The enum whose name is `value`; sar::InputError listing the names otherwise.
template <typename E>
E enum_of(const std::vector<std::pair<E, std::string>>& names, const std::string& value,
          const std::string& path) {
  std::string all;
  for (const auto& [e, n] : names) {
    if (n == value) return e;
    all += (all.empty() ? "" : ", ") + n;
  }
  throw InputError(path + ": '" + value + "' is not one of " + all);
}

/// How deep a file of ours may nest (GeoJSON's MultiPolygon needs 4; 64 is room for any real one).
inline constexpr int kMaxJsonDepth = 64;

/// Parses JSON text from outside, refusing nesting deeper than kMaxJsonDepth: a document nested a
/// hundred thousand levels deep parses iteratively but is serialised and destroyed recursively,
/// which overflows the stack. A key given twice in one object is refused too: the parser would
/// keep the last silently, and a mission whose second `altitude_m` wins is a plausible wrong
/// answer. sar::InputError names `source` (syntax, depth, the key, a number like 1e999).
[[nodiscard]] inline nlohmann::json parse_json(const std::string& text, const std::string& source) {
  // Notepad's "Unicode" is UTF-16: the parser would only say "invalid literal" at byte 1.
  const bool utf16 = text.rfind("\xFF\xFE", 0) == 0 || text.rfind("\xFE\xFF", 0) == 0 ||
                     (text.size() >= 2 && (text[0] == '\0' || text[1] == '\0'));
  if (utf16) throw InputError(source + ": UTF-16 (or UTF-32) text; JSON files must be UTF-8");
  // The parser takes a NUL byte for the end of the text: what follows one would be dropped unread.
  if (const auto nul = text.find('\0'); nul != std::string::npos)
    throw InputError(source + ": a NUL byte at offset " + std::to_string(nul) + "; not JSON text");
  // A key as JSON writes it (control characters escaped), cut short: it goes into a message.
  auto quoted = [](const std::string& key) {
    const std::string q = nlohmann::json(key).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return q.size() <= 66 ? q : q.substr(0, 60) + "...\"";
  };
  using Event = nlohmann::json::parse_event_t;
  std::vector<std::set<std::string>> keys_of_open_objects;
  try {
    return nlohmann::json::parse(text, [&](int depth, Event event, nlohmann::json& parsed) {
      if (depth > kMaxJsonDepth)
        throw InputError(source + ": nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      if (event == Event::object_start) keys_of_open_objects.emplace_back();
      if (event == Event::object_end && !keys_of_open_objects.empty()) keys_of_open_objects.pop_back();
      if (event == Event::key && !keys_of_open_objects.empty() &&
          !keys_of_open_objects.back().insert(parsed.get<std::string>()).second)
        throw InputError(source + ": key " + quoted(parsed.get<std::string>()) + " appears twice in one object");
      return true;
    });
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": not valid JSON: " + e.what());
  }
}

// A JSON object at a key path: typed getters with ranges, and a check that no key is unknown.
/// A JSON object at a key path (kept by reference: the document must outlive it).
class Node {
 public:
  Node(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw InputError(path_ + ": expected an object");
  }
  void only(const std::set<std::string>& keys) const {
    for (const auto& [k, _] : j_.items())
      if (!keys.count(k)) throw InputError(at(k) + ": unknown key");
  }
  bool has(const std::string& k) const { return j_.contains(k); }
  double number(const std::string& k, double lo, double hi,
                std::optional<double> fallback = std::nullopt) const {
    if (!j_.contains(k)) {
      if (fallback) return *fallback;
      throw InputError(at(k) + ": missing");
    }
    const auto& v = j_[k];
    if (!v.is_number()) throw InputError(at(k) + ": expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi)
      throw InputError(at(k) + ": " + format_number(d) + " is outside [" + format_number(lo) + ", " +
                       format_number(hi) + "]");
    return d;
  }
  std::string string(const std::string& k, std::optional<std::string> fallback = std::nullopt) const {
    if (!j_.contains(k)) {
      if (fallback) return *fallback;
      throw InputError(at(k) + ": missing");
    }
    if (!j_[k].is_string()) throw InputError(at(k) + ": expected a string");
    return j_[k].get<std::string>();
  }
  bool boolean(const std::string& k, std::optional<bool> fallback = std::nullopt) const {
    if (!j_.contains(k)) {
      if (fallback) return *fallback;
      throw InputError(at(k) + ": missing");
    }
    if (!j_[k].is_boolean()) throw InputError(at(k) + ": expected true or false");
    return j_[k].get<bool>();
  }
  long integer(const std::string& k, long lo, long hi, std::optional<long> fallback = std::nullopt) const {
    if (!j_.contains(k)) {
      if (fallback) return *fallback;
      throw InputError(at(k) + ": missing");
    }
    if (!j_[k].is_number_integer()) throw InputError(at(k) + ": expected a whole number");
    const long v = j_[k].get<long>();
    if (v < lo || v > hi)
      throw InputError(at(k) + ": " + std::to_string(v) + " is outside [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]");
    return v;
  }
  Node object(const std::string& k) const {
    if (!j_.contains(k)) throw InputError(at(k) + ": missing");
    return Node(j_[k], at(k));
  }
  const nlohmann::json& array(const std::string& k) const {
    static const nlohmann::json empty = nlohmann::json::array();
    if (!j_.contains(k)) return empty;
    if (!j_[k].is_array()) throw InputError(at(k) + ": expected an array");
    return j_[k];
  }
  std::string at(const std::string& k) const { return path_ + "." + k; }
  const nlohmann::json& json() const { return j_; }

 private:
  const nlohmann::json& j_;
  std::string path_;
};

}  // namespace sar::geo
