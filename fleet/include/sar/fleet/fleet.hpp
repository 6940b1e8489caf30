// The fleet over Cyclone DDS (docs/fleet.md): what each helicopter publishes of its onboard map and
// what the ground station takes, validated. The DDS types (fleet/idl/fleet.idl, compiled by idlc)
// stay inside this layer; callers see the map's own types.
#pragma once

#include <sar/db/database.hpp>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace sar::fleet {

/// DDS domain ids: 0 to 232 (the RTPS port mapping); Cyclone DDS Security's governance parser
/// accepts only 0 to 230, so a secured participant must keep to those.
inline constexpr int kMaxDomainId = 232;
inline constexpr int kMaxSecureDomainId = 230;

/// Where a fleet's traffic goes. Every run on one machine (tests, benchmarks, `--processes`) uses
/// loopback_config(); the field uses a configuration file of its own (docs/fleet.md).
struct Settings {
  int domain_id = 0;
  /// The DDS partition of one mission: two missions on one network (or two test runs on one
  /// machine) never see each other's samples.
  std::string partition = "sar";
  /// Cyclone DDS XML configuration (the text, not a file name).
  std::string config_xml;
  /// DDS Security: the folder scripts/fleet-keys wrote (empty: none), and whose keys these are
  /// ("ground" or a vehicle id).
  std::string keys_dir, identity;
};

/// Loopback only, multicast off, the peers listed as 127.0.0.1: discovery and data never leave
/// this machine. `max_participants` bounds the unicast discovery ports probed.
[[nodiscard]] std::string loopback_config(int max_participants = 40);

/// CPU seconds this process has spent in DDS's own threads (Cyclone names them: recv, tev, dq.*,
/// gc, ...; the program's threads keep the name `main_thread_name`).
[[nodiscard]] double dds_threads_cpu_s(const std::string& main_thread_name);

/// Test keys for DDS Security (scripts/fleet-keys, embedded): a CA, a certificate and signed
/// permissions for "ground" and each vehicle id (each vehicle may write only in partition/<id>),
/// and the signed governance, into `dir` (new or empty). sar::InputError with the script's
/// message when it refuses (an id or partition it cannot put in a certificate).
void make_test_keys(const std::filesystem::path& dir, int domain_id, const std::string& partition,
                    const std::vector<std::string>& vehicle_ids);

/// A vehicle's pose and the corners of its thermal camera's ground footprint (local metres).
struct VehicleState {
  std::string vehicle_id;
  double t_s = 0, north_m = 0, east_m = 0, down_m = 0, yaw_deg = 0;
  std::vector<std::pair<double, double>> footprint_ne_m;  ///< at most kMaxFootprintPoints
  static constexpr std::size_t kMaxFootprintPoints = 8;
};

/// A location of a vehicle's onboard map as it stands.
struct LocationSample {
  std::string vehicle_id;
  db::Location location;
  std::int64_t first_kept_observation_id = 0;
};

struct BodyObservationSample {
  std::string vehicle_id;
  db::BodyObservation observation;
};

struct Confirmation {
  std::string vehicle_id;
  std::int64_t location_id = 0;
  double t_s = 0, north_m = 0, east_m = 0, p_body = 0;
  /// On receipt: seconds from its writing (source timestamp) to its taking; -1 when not known.
  double transit_s = -1;
};

/// What arrived of one vehicle: samples and their payload bytes (the IDL structs' sizes).
struct Traffic {
  std::int64_t samples = 0, bytes = 0;
};

struct Health {
  std::string vehicle_id;
  std::string phase;
  double t_s = 0;
  std::int64_t frames_processed = 0, frames_dropped = 0, frames_recorded = 0, candidates = 0, bodies_confirmed = 0;
  std::int64_t locations_published = 0, body_observations_published = 0;
  double detector_ms_per_frame = 0;
  double detector_cpu_s = 0, dds_cpu_s = 0;
  bool landed = false;
  std::string failure;
};

/// One DDS domain participant with the fleet's topics. Not copyable; closes everything it opened.
class Participant {
 public:
  explicit Participant(const Settings& settings);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  struct Handles;
  [[nodiscard]] Handles& handles() { return *handles_; }

 private:
  std::unique_ptr<Handles> handles_;
};

/// A vehicle's writers. Locations, body observations, confirmations and health are reliable and
/// transient-local, one sample kept per instance: a ground station started late, or restarted,
/// receives the whole map as it stands.
class VehiclePublisher {
 public:
  VehiclePublisher(Participant& participant, std::string vehicle_id);
  ~VehiclePublisher();
  VehiclePublisher(const VehiclePublisher&) = delete;
  VehiclePublisher& operator=(const VehiclePublisher&) = delete;

  void publish(const VehicleState& state);
  void publish(const LocationSample& location);
  void publish(const BodyObservationSample& observation);
  void publish(const Confirmation& confirmation);
  void publish(const Health& health);
  /// Confirmations the fleet's other vehicles published since the last call, those that pass
  /// validate() against `vehicle_ids`; why the others were refused in `rejected`.
  [[nodiscard]] std::vector<Confirmation> take_peer_confirmations(const std::set<std::string>& vehicle_ids,
                                                                  std::vector<std::string>& rejected);
  /// Whether a ground station of this partition has said it wrote the mission's outputs.
  [[nodiscard]] bool ground_complete();
  /// Waits until every matched reader has acknowledged every sample; false on timeout.
  bool wait_for_acks(double timeout_s);
  [[nodiscard]] const std::string& vehicle_id() const { return vehicle_id_; }

 private:
  Participant& participant_;
  std::string vehicle_id_;
  struct Writers;
  std::unique_ptr<Writers> writers_;
};

/// What the ground station took in one call: only samples that passed validate_*.
struct Taken {
  std::vector<VehicleState> states;
  std::vector<LocationSample> locations;
  std::vector<BodyObservationSample> body_observations;
  std::vector<Confirmation> confirmations;
  std::vector<Health> health;
  std::vector<std::string> rejected;  ///< why each refused sample was refused
  std::map<std::string, Traffic> traffic;  ///< by vehicle, every sample taken (refused ones too)
  /// Vehicles whose health has stopped (no sample within the liveliness lease, or its writer
  /// gone) since the last call; each once until it is heard again.
  std::vector<std::string> lost;
  [[nodiscard]] bool empty() const {
    return states.empty() && locations.empty() && body_observations.empty() && confirmations.empty() &&
           health.empty() && rejected.empty() && lost.empty() && traffic.empty();
  }
};

/// The ground station's readers, for the mission's vehicles only.
class GroundSubscriber {
 public:
  GroundSubscriber(Participant& participant, std::set<std::string> vehicle_ids);
  ~GroundSubscriber();
  GroundSubscriber(const GroundSubscriber&) = delete;
  GroundSubscriber& operator=(const GroundSubscriber&) = delete;

  /// Waits up to timeout_s for data, then takes everything there is.
  [[nodiscard]] Taken take(double timeout_s);
  void publish_status(bool complete, std::int64_t locations_received);

 private:
  Participant& participant_;
  std::set<std::string> vehicle_ids_;
  struct Readers;
  std::unique_ptr<Readers> readers_;
  /// The writer (DDS publication handle) that speaks for each vehicle on each topic: a second
  /// process claiming the same id is refused until the first one's writer is gone.
  std::map<std::pair<int, std::string>, std::uint64_t> claimed_;
  [[nodiscard]] std::string claim(int topic, const std::string& vehicle_id, std::uint64_t writer);
  void release(const std::string& vehicle_id);
  /// When each vehicle's health last arrived: a vehicle silent for the liveliness lease is lost.
  std::map<std::string, std::chrono::steady_clock::time_point> last_health_;
  std::set<std::string> reported_lost_;
};

// Checks of a received sample against the mission: an empty string when it may enter a map, else
// why not. Declared here so that tests can feed them what a hostile participant would send.
[[nodiscard]] std::string validate(const VehicleState& s, const std::set<std::string>& vehicle_ids);
[[nodiscard]] std::string validate(const LocationSample& s, const std::set<std::string>& vehicle_ids);
[[nodiscard]] std::string validate(const BodyObservationSample& s, const std::set<std::string>& vehicle_ids);
[[nodiscard]] std::string validate(const Confirmation& s, const std::set<std::string>& vehicle_ids);
[[nodiscard]] std::string validate(const Health& s, const std::set<std::string>& vehicle_ids);

}  // namespace sar::fleet
