// Subcommands of the `sar` binary. Each registers itself on the CLI11 app; the binary's main only
// wires them up and maps errors to exit codes (sar::InputError -> 2).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace sar::executive {

/// A subcommand's action, run after parsing; returns the process exit code.
using Action = std::function<int()>;

/// `sar geo ...`: geometry tools (locate).
void add_geo_commands(CLI::App& app, Action& action);

/// `sar db ...`: export, merge, import-regions.
void add_db_commands(CLI::App& app, Action& action);

/// `sar mission run`: the whole search mission.
void add_mission_commands(CLI::App& app, Action& action);

/// `sar detect FLIGHT... --out DIR`: the detector over recorded flights, after landing.
void add_detect_command(CLI::App& app, Action& action);

/// `sar plan ...`: scan, delivery.
void add_plan_commands(CLI::App& app, Action& action);

}  // namespace sar::executive
