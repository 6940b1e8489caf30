// The one binary: `sar <layer> <verb> ...`. Exit codes: 0 ok, 1 runtime failure, 2 bad input.
#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>
#include <sar/tools/commands.hpp>

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"sar: onboard search and rescue for unmanned helicopters"};
  app.require_subcommand(1);
  sar::executive::Action action;
  sar::executive::add_geo_commands(app, action);
  sar::executive::add_db_commands(app, action);
  sar::executive::add_plan_commands(app, action);
  sar::executive::add_mission_commands(app, action);
  sar::executive::add_detect_command(app, action);
  sar::tools::add_eval_commands(app, action);
  sar::tools::add_train_commands(app, action);
  sar::tools::add_bench_commands(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return action ? action() : 0;
  } catch (const sar::InputError& e) {
    std::cerr << "sar: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "sar: failed: " << e.what() << "\n";
    return 1;
  }
}
