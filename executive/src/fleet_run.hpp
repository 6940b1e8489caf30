// The fleet in the shape it has in the field (docs/fleet.md): one process per helicopter
// (`sar vehicle run`), a ground station (`sar ground run`) that keeps the merged map live and
// writes the mission's outputs, and `sar mission run --processes`, which starts them all here.
#pragma once

#include "mission_run.hpp"

#include <sar/fleet/fleet.hpp>

#include <functional>
#include <set>
#include <string>

namespace sar::executive {

struct FleetOptions {
  int domain_id = -1;      ///< -1: domain 0; for `--processes`, a domain of the run's own
  std::string partition;   ///< empty: "sar-" and the mission's name
  std::string dds_config;  ///< a Cyclone DDS XML file; empty: loopback only (fleet::loopback_config)
  std::string vehicle;     ///< `sar vehicle run --vehicle`
  bool resume = false;     ///< `sar vehicle run --resume`: go on with the onboard map in --out
  double linger_s = 600;   ///< after landing, how long a vehicle waits for the ground to finish
  double silence_s = 600;  ///< the ground gives up on a fleet it has not heard for this long
  std::string keys_dir;    ///< DDS Security keys (scripts/fleet-keys); empty: none
  bool insecure = false;   ///< `--processes` without DDS Security
};

/// The DDS settings of the participant `identity` ("ground" or a vehicle id).
[[nodiscard]] fleet::Settings fleet_settings(const Mission& mission, const FleetOptions& options,
                                             const std::string& identity);

/// One helicopter: its platform vehicle, detector and onboard map, published as they grow.
int run_vehicle(const Mission& mission, const RunOptions& options, const FleetOptions& fleet);

/// The ground station into `folder`. `on_listening` runs once its readers exist (the supervisor
/// starts the vehicles then); `gone` names vehicles whose processes are known to have ended.
int run_ground(const Mission& mission, const RunOptions& options, const FleetOptions& fleet, OutputFolder& folder,
               const std::function<void()>& on_listening = {},
               const std::function<std::set<std::string>()>& gone = {});

/// `sar mission run --processes`: the ground station here, one `sar vehicle run` process per vehicle.
int run_processes(const Mission& mission, const RunOptions& options, const FleetOptions& fleet);

/// --domain, --partition, --dds-config, --keys.
void add_fleet_options(CLI::App* cmd, FleetOptions& options);

}  // namespace sar::executive
