// The onboard binary: what runs on a vehicle's computer, the executive and its plugin host and
// nothing of the ground's measurement tools (no simulator, no evaluation, no benchmarks): it
// links neither sar::sim nor sar::tools (tests/executive/cli_test.cpp reads its link line).
// A simulated run leaves truth.geojson for `sar eval mission` on the ground.
#include <sar/executive/commands.hpp>

int main(int argc, char** argv) {
  CLI::App app{"sar-onboard: the mission executive of a search-and-rescue helicopter"};
  app.require_subcommand(1);
  sar::executive::Action action;
  sar::executive::add_geo_commands(app, action);
  sar::executive::add_db_commands(app, action);
  sar::executive::add_plan_commands(app, action);
  sar::executive::add_mission_commands(app, action);
  sar::executive::add_fleet_commands(app, action);
  sar::executive::add_detect_command(app, action);
  return sar::executive::run_command_line(app, action, argc, argv);
}
