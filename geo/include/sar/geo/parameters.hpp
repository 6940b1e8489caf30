// Every tunable parameter is declared once, with unit, default and range (the PX4 way), in a table
// that parsers, `--help` and the docs use; loaded from JSON with an error naming the key path.
// docs/detection-config.md lists the same tables; a test keeps the two in step.
#pragma once

#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <vector>

namespace sar::geo {

/// One configuration key of a config struct T, bound to a double, int or bool member.
template <typename T>
struct Parameter {
  const char* key;
  const char* unit;
  double min_value;
  double max_value;
  const char* doc;
  double T::*as_double = nullptr;
  int T::*as_int = nullptr;
  bool T::*as_bool = nullptr;

  [[nodiscard]] double get(const T& c) const {
    return as_double ? c.*as_double : as_int ? c.*as_int : static_cast<double>(c.*as_bool);
  }
};

/// The table of a base's parameters for a config struct derived from it (a member of the base is
/// a member of the derived struct).
template <typename Derived, typename Base>
[[nodiscard]] std::vector<Parameter<Derived>> inherited(const std::vector<Parameter<Base>>& base) {
  std::vector<Parameter<Derived>> out;
  for (const auto& p : base)
    out.push_back({p.key, p.unit, p.min_value, p.max_value, p.doc, p.as_double, p.as_int, p.as_bool});
  return out;
}

/// The entry for `key` (sar::InputError when the table has none: a programming error).
template <typename T>
[[nodiscard]] const Parameter<T>& parameter(const std::vector<Parameter<T>>& table, const std::string& key) {
  for (const auto& p : table)
    if (key == p.key) return p;
  throw InputError("no parameter '" + key + "'");
}

/// Checks every member of `config` against its range (sar::InputError naming key_path.key).
template <typename T>
void validate_parameters(const std::vector<Parameter<T>>& table, const T& config, const std::string& key_path) {
  for (const auto& p : table) {
    const double v = p.get(config);
    if (!std::isfinite(v) || v < p.min_value || v > p.max_value)
      throw InputError(key_path + "." + p.key + ": " + format_number(v) + " is outside [" +
                       format_number(p.min_value) + ", " + format_number(p.max_value) + "] " + p.unit);
  }
}

/// Sets the members of `config` named by the keys of `object`; throws sar::InputError naming
/// key_path.key for an unknown key, a wrong type or a value out of range.
template <typename T>
void apply_parameters(const std::vector<Parameter<T>>& table, const nlohmann::json& object,
                      const std::string& key_path, T& config) {
  if (!object.is_object()) throw InputError(key_path + ": expected an object");
  for (const auto& [key, value] : object.items()) {
    const Parameter<T>* found = nullptr;
    for (const auto& p : table)
      if (key == p.key) found = &p;
    if (!found) throw InputError(key_path + "." + key + ": unknown key");
    const std::string where = key_path + "." + key;
    if (found->as_bool) {
      if (!value.is_boolean()) throw InputError(where + ": expected true or false");
      config.*(found->as_bool) = value.template get<bool>();
    } else if (found->as_int) {
      if (!value.is_number_integer()) throw InputError(where + ": expected an integer");
      // Range first: a 64-bit integer would wrap into range as an int.
      const double d = value.template get<double>();
      if (d < found->min_value || d > found->max_value)
        throw InputError(where + ": " + format_number(d) + " is outside [" + format_number(found->min_value) + ", " +
                         format_number(found->max_value) + "] " + found->unit);
      config.*(found->as_int) = value.template get<int>();
    } else {
      if (!value.is_number()) throw InputError(where + ": expected a number");
      config.*(found->as_double) = value.template get<double>();
    }
  }
  validate_parameters(table, config, key_path);
}

}  // namespace sar::geo
