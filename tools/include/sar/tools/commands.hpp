// `sar eval ...` and `sar bench ...`: measurement tools over the libraries.
#pragma once

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace sar::tools {

using Action = std::function<int()>;

/// Reads a JSON file; sar::InputError naming it when it cannot be read or parsed.
[[nodiscard]] nlohmann::json read_json_file(const std::string& file);

/// --images and --annotations of the thermal commands: one folder each, repeatable in pairs.
void add_labelled_folder_options(CLI::App& command, std::vector<std::string>& images,
                                 std::vector<std::string>& annotations);

void add_eval_commands(CLI::App& app, Action& action);
void add_bench_commands(CLI::App& app, Action& action);
void add_train_commands(CLI::App& app, Action& action);

}  // namespace sar::tools
