// `sar eval ...` and `sar bench ...`: measurement tools over the libraries.
#pragma once

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>

namespace sar::tools {

using Action = std::function<int()>;

/// Reads a JSON file; sar::InputError naming it when it cannot be read or parsed.
[[nodiscard]] nlohmann::json read_json_file(const std::string& file);

void add_eval_commands(CLI::App& app, Action& action);
void add_bench_commands(CLI::App& app, Action& action);
void add_train_commands(CLI::App& app, Action& action);

}  // namespace sar::tools
