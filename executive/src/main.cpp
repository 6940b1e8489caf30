// The ground binary: `sar <layer> <verb> ...`, the executive with the measurement tools (eval,
// train, bench). Exit codes: 0 ok, 1 runtime failure, 2 bad input.
#include <sar/executive/commands.hpp>
#include <sar/tools/commands.hpp>
#include <sar/tools/mission_eval.hpp>


int main(int argc, char** argv) {
  CLI::App app{"sar: onboard search and rescue for unmanned helicopters"};
  app.require_subcommand(1);
  sar::executive::Action action;
  sar::executive::add_geo_commands(app, action);
  sar::executive::add_db_commands(app, action);
  sar::executive::add_plan_commands(app, action);
  // On the ground a simulated run is judged against its truth at once (tools/).
  const sar::executive::Evaluator evaluate = [](const std::filesystem::path& out) {
    return sar::tools::evaluate_mission(out);
  };
  sar::executive::add_mission_commands(app, action, evaluate);
  sar::executive::add_fleet_commands(app, action, evaluate);
  sar::executive::add_detect_command(app, action, evaluate);
  sar::tools::add_eval_commands(app, action);
  sar::tools::add_train_commands(app, action);
  sar::tools::add_bench_commands(app, action);
  return sar::executive::run_command_line(app, action, argc, argv);
}
