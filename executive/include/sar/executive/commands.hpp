// Subcommands of the `sar` binary. Each registers itself on the CLI11 app; the binary's main only
// wires them up and maps errors to exit codes (sar::InputError -> 2).
#pragma once

#include <sar/geo/parameters.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace sar::executive {

/// A subcommand's action, run after parsing; returns the process exit code.
using Action = std::function<int()>;

/// Evaluates a run's output folder against its truth.geojson (the ground tools' evaluation; the
/// onboard binary has none).
using Evaluator = std::function<nlohmann::json(const std::filesystem::path& outdir)>;

/// `sar geo ...`: geometry tools (locate).
void add_geo_commands(CLI::App& app, Action& action);

/// `sar db ...`: export, merge, import-regions.
void add_db_commands(CLI::App& app, Action& action);

/// `sar mission run`: the whole search mission.
void add_mission_commands(CLI::App& app, Action& action, Evaluator evaluator = {});

/// `sar vehicle run` and `sar ground run`: the fleet's processes over Cyclone DDS (docs/fleet.md).
void add_fleet_commands(CLI::App& app, Action& action, Evaluator evaluator = {});

/// `sar detect FLIGHT... --out DIR`: the detector over recorded flights, after landing.
void add_detect_command(CLI::App& app, Action& action, Evaluator evaluator = {});

/// `sar plan ...`: scan, delivery.
void add_plan_commands(CLI::App& app, Action& action);

/// A command-line number that is finite (CLI11's Range lets NaN through): combine with a range,
/// `->check(finite_number() & CLI::Range(lo, hi))`.
[[nodiscard]] CLI::Validator finite_number();

/// A command-line option for one declared parameter of `config` (its default, unit, range and
/// meaning from the table: the declaration the files' parsers and the docs use too).
template <typename T>
CLI::Option* add_parameter_option(CLI::App* app, const std::vector<geo::Parameter<T>>& table, const std::string& key,
                                  const std::string& flag, T& config) {
  const geo::Parameter<T>& p = geo::parameter(table, key);
  return app->add_option(flag, config.*(p.as_double), std::string(p.doc) + " (" + p.unit + ", `" + key + "`)")
      ->capture_default_str()
      ->check(finite_number() & CLI::Range(p.min_value, p.max_value));
}

/// Parses the command line and runs the chosen action, mapping errors to exit codes: 0 ok,
/// 1 runtime failure, 2 bad input (sar::InputError or a command-line error), with the message.
int run_command_line(CLI::App& app, Action& action, int argc, char** argv);

}  // namespace sar::executive
