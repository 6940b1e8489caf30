// The fleet's DDS entities (Cyclone DDS C API) and the checks every received sample passes.
#include <sar/fleet/fleet.hpp>

#include <sar/geo/error.hpp>

#include "fleet_types.h"

#include <dds/dds.h>
#include <dds/security/dds_security_api_defs.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include <unistd.h>

namespace sar::fleet {
namespace {

constexpr std::size_t kIdChars = 32;  // string<32> in fleet_types.idl

[[noreturn]] void dds_fail(const std::string& what, dds_return_t rc) {
  throw RuntimeFault("DDS: " + what + " failed: " + dds_strretcode(rc));
}

dds_entity_t checked(dds_entity_t e, const std::string& what) {
  if (e < 0) dds_fail(what, e);
  return e;
}

void copy_id(char (&out)[kIdChars + 1], const std::string& id) {
  std::memset(out, 0, sizeof out);
  std::memcpy(out, id.data(), std::min(id.size(), kIdChars));
}

// A fixed-size text field as received: up to its first NUL (a hostile sender may leave none).
template <std::size_t N>
std::string text_of(const char (&field)[N]) {
  return std::string(field, strnlen(field, N));
}

// One domain per domain id and process, shared by its participants (Cyclone allows one).
struct DomainRegistry {
  std::mutex mutex;
  std::map<int, std::pair<dds_entity_t, int>> domains;  // id -> (entity, participants)
};
DomainRegistry& registry() {
  static DomainRegistry r;
  return r;
}

// Reliable, transient-local, one sample per instance kept: the map as it stands, for late joiners.
dds_qos_t* state_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  return q;
}

constexpr dds_duration_t kHealthLease = DDS_SECS(3);

// DDS Security on a participant (its QoS properties): the keys scripts/fleet-keys wrote, for the
// participant named `identity` (ID.pem, ID.key, ID-permissions.p7s; ca.pem, governance.p7s).
void set_security(dds_qos_t* q, const std::string& keys_dir, const std::string& identity) {
  namespace fs = std::filesystem;
  if (identity.empty()) throw InputError("--keys " + keys_dir + ": no participant name to take the keys of");
  const fs::path dir = fs::absolute(keys_dir);
  const auto file = [&](const std::string& name) {
    const fs::path f = dir / name;
    std::error_code ec;
    if (!fs::is_regular_file(f, ec))
      throw InputError("--keys " + keys_dir + ": " + f.string() + " is missing (made by scripts/fleet-keys for '" + identity + "'?)");
    return "file:" + f.string();
  };
  const std::string plugins = SAR_DDS_SECURITY_PLUGIN_DIR;
  const std::pair<const char*, std::string> props[] = {
      {DDS_SEC_PROP_AUTH_LIBRARY_PATH, plugins + "/libdds_security_auth.so"},
      {DDS_SEC_PROP_AUTH_LIBRARY_INIT, "init_authentication"},
      {DDS_SEC_PROP_AUTH_LIBRARY_FINALIZE, "finalize_authentication"},
      {DDS_SEC_PROP_AUTH_IDENTITY_CA, file("ca.pem")},
      {DDS_SEC_PROP_AUTH_PRIV_KEY, file(identity + ".key")},
      {DDS_SEC_PROP_AUTH_IDENTITY_CERT, file(identity + ".pem")},
      {DDS_SEC_PROP_ACCESS_LIBRARY_PATH, plugins + "/libdds_security_ac.so"},
      {DDS_SEC_PROP_ACCESS_LIBRARY_INIT, "init_access_control"},
      {DDS_SEC_PROP_ACCESS_LIBRARY_FINALIZE, "finalize_access_control"},
      {DDS_SEC_PROP_ACCESS_PERMISSIONS_CA, file("ca.pem")},
      {DDS_SEC_PROP_ACCESS_GOVERNANCE, file("governance.p7s")},
      {DDS_SEC_PROP_ACCESS_PERMISSIONS, file(identity + "-permissions.p7s")},
      {DDS_SEC_PROP_CRYPTO_LIBRARY_PATH, plugins + "/libdds_security_crypto.so"},
      {DDS_SEC_PROP_CRYPTO_LIBRARY_INIT, "init_crypto"},
      {DDS_SEC_PROP_CRYPTO_LIBRARY_FINALIZE, "finalize_crypto"},
  };
  for (const auto& [name, value] : props) dds_qset_prop(q, name, value.c_str());
}

}  // namespace

std::string loopback_config(int max_participants) {
  return "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain Id=\"any\">"
         "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General>"
         "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>" +
         std::to_string(max_participants) +
         "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
         "</Domain></CycloneDDS>";
}

struct Participant::Handles {
  int domain_id = 0;
  std::string partition;  // the mission's; each vehicle publishes in partition/<its id>
  dds_entity_t participant = 0;
  dds_entity_t state = 0, location = 0, body = 0, confirmation = 0, health = 0, ground = 0;  // topics
  // A publisher or subscriber in these partitions.
  dds_entity_t publisher(const std::vector<std::string>& partitions) const { return endpoint_group(partitions, true); }
  dds_entity_t subscriber(const std::vector<std::string>& partitions) const { return endpoint_group(partitions, false); }

 private:
  dds_entity_t endpoint_group(const std::vector<std::string>& partitions, bool publisher) const {
    std::vector<const char*> names;
    for (const auto& n : partitions) names.push_back(n.c_str());
    dds_qos_t* q = dds_create_qos();
    dds_qset_partition(q, static_cast<uint32_t>(names.size()), names.data());
    const dds_entity_t e = publisher ? dds_create_publisher(participant, q, nullptr) : dds_create_subscriber(participant, q, nullptr);
    dds_delete_qos(q);
    return checked(e, publisher ? "publisher" : "subscriber");
  }
};

Participant::Participant(const Settings& s) : handles_(std::make_unique<Handles>()) {
  if (s.domain_id < 0 || s.domain_id > kMaxDomainId)
    throw InputError("--domain " + std::to_string(s.domain_id) + ": DDS domain ids are 0 to " +
                     std::to_string(kMaxDomainId));
  if (!s.keys_dir.empty() && s.domain_id > kMaxSecureDomainId)
    throw InputError("--domain " + std::to_string(s.domain_id) +
                     " with --keys: Cyclone DDS Security takes domain ids 0 to " +
                     std::to_string(kMaxSecureDomainId) + " only");
  if (s.partition.empty() || s.partition.size() > 200 || s.partition.find_first_of("*?[]\\") != std::string::npos)
    throw InputError("--partition '" + s.partition.substr(0, 60) + "': 1 to 200 characters, none of * ? [ ] \\");
  Handles& h = *handles_;
  h.domain_id = s.domain_id;
  {
    std::lock_guard lock(registry().mutex);
    auto& [domain, users] = registry().domains[s.domain_id];
    if (users == 0) {
      domain = dds_create_domain(static_cast<dds_domainid_t>(s.domain_id),
                                 s.config_xml.empty() ? loopback_config().c_str() : s.config_xml.c_str());
      if (domain < 0) {
        registry().domains.erase(s.domain_id);
        dds_fail("creating domain " + std::to_string(s.domain_id) + " from its configuration", domain);
      }
    }
    ++users;
  }
  h.partition = s.partition;
  try {
    dds_qos_t* pq = dds_create_qos();
    if (!s.keys_dir.empty()) set_security(pq, s.keys_dir, s.identity);
    h.participant = dds_create_participant(static_cast<dds_domainid_t>(s.domain_id), pq, nullptr);
    dds_delete_qos(pq);
    if (h.participant < 0 && !s.keys_dir.empty())
      throw InputError("--keys " + s.keys_dir + ": DDS Security refused the participant '" + s.identity + "' (" +
                       dds_strretcode(h.participant) + "): a certificate, key or signed document of another CA or domain?");
    checked(h.participant, "participant");
    h.state = checked(dds_create_topic(h.participant, &sar_fleet_VehicleState_desc, "sar_vehicle_state", nullptr, nullptr), "topic");
    h.location = checked(dds_create_topic(h.participant, &sar_fleet_Location_desc, "sar_location", nullptr, nullptr), "topic");
    h.body = checked(dds_create_topic(h.participant, &sar_fleet_BodyObservation_desc, "sar_body_observation", nullptr, nullptr), "topic");
    h.confirmation = checked(dds_create_topic(h.participant, &sar_fleet_Confirmation_desc, "sar_confirmation", nullptr, nullptr), "topic");
    h.health = checked(dds_create_topic(h.participant, &sar_fleet_Health_desc, "sar_health", nullptr, nullptr), "topic");
    h.ground = checked(dds_create_topic(h.participant, &sar_fleet_GroundStatus_desc, "sar_ground_status", nullptr, nullptr), "topic");
  } catch (...) {
    this->~Participant();
    throw;
  }
}

Participant::~Participant() {
  if (!handles_) return;
  if (handles_->participant > 0) dds_delete(handles_->participant);
  std::lock_guard lock(registry().mutex);
  auto it = registry().domains.find(handles_->domain_id);
  if (it != registry().domains.end() && --it->second.second == 0) {
    dds_delete(it->second.first);
    registry().domains.erase(it);
  }
  handles_.reset();
}

// --------------------------------------------------------------------------------------------
// Vehicle

struct VehiclePublisher::Writers {
  dds_entity_t state = 0, location = 0, body = 0, confirmation = 0, health = 0, ground_reader = 0, peer_reader = 0;
};

VehiclePublisher::VehiclePublisher(Participant& p, std::string vehicle_id)
    : participant_(p), vehicle_id_(std::move(vehicle_id)), writers_(std::make_unique<Writers>()) {
  if (vehicle_id_.empty() || vehicle_id_.size() > kIdChars)
    throw InputError("vehicle id '" + vehicle_id_.substr(0, 60) + "': 1 to " + std::to_string(kIdChars) + " characters");
  auto& h = p.handles();
  // Its own partition: the ground knows whose a sample is by where it arrived, and the fleet's
  // permissions let each vehicle write only there.
  const dds_entity_t publisher = h.publisher({h.partition + "/" + vehicle_id_});
  const dds_entity_t from_ground = h.subscriber({h.partition}), from_peers = h.subscriber({h.partition + "/*"});
  dds_qos_t* q = state_qos();
  writers_->location = checked(dds_create_writer(publisher, h.location, q, nullptr), "location writer");
  writers_->body = checked(dds_create_writer(publisher, h.body, q, nullptr), "body observation writer");
  writers_->confirmation = checked(dds_create_writer(publisher, h.confirmation, q, nullptr), "confirmation writer");
  writers_->ground_reader = checked(dds_create_reader(from_ground, h.ground, q, nullptr), "ground status reader");
  writers_->peer_reader = checked(dds_create_reader(from_peers, h.confirmation, q, nullptr), "confirmation reader");
  // Health asserts the vehicle's liveliness each time it is written: a process that dies stops
  // writing, and the ground sees its instance without writers within the lease.
  dds_qset_liveliness(q, DDS_LIVELINESS_MANUAL_BY_TOPIC, kHealthLease);
  writers_->health = checked(dds_create_writer(publisher, h.health, q, nullptr), "health writer");
  dds_delete_qos(q);
  dds_qos_t* s = dds_create_qos();
  dds_qset_reliability(s, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(s, DDS_HISTORY_KEEP_LAST, 1);
  writers_->state = checked(dds_create_writer(publisher, h.state, s, nullptr), "state writer");
  dds_delete_qos(s);
}

VehiclePublisher::~VehiclePublisher() {
  for (dds_entity_t e : {writers_->state, writers_->location, writers_->body, writers_->confirmation, writers_->health,
                         writers_->ground_reader, writers_->peer_reader})
    if (e > 0) dds_delete(e);
}

namespace {
void write(dds_entity_t writer, const void* sample, const char* what) {
  if (const dds_return_t rc = dds_write(writer, sample); rc < 0) dds_fail(std::string("writing a ") + what, rc);
}
}  // namespace

void VehiclePublisher::publish(const VehicleState& s) {
  sar_fleet_VehicleState m{};
  copy_id(m.vehicle_id, s.vehicle_id.empty() ? vehicle_id_ : s.vehicle_id);
  m.t_s = s.t_s;
  m.north_m = s.north_m;
  m.east_m = s.east_m;
  m.down_m = s.down_m;
  m.yaw_deg = s.yaw_deg;
  const std::size_t n = std::min(s.footprint_ne_m.size(), VehicleState::kMaxFootprintPoints);
  m.footprint_points = static_cast<uint8_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.footprint_north_m[i] = s.footprint_ne_m[i].first;
    m.footprint_east_m[i] = s.footprint_ne_m[i].second;
  }
  write(writers_->state, &m, "vehicle state");
}

void VehiclePublisher::publish(const LocationSample& s) {
  const db::Location& l = s.location;
  sar_fleet_Location m{};
  copy_id(m.vehicle_id, s.vehicle_id.empty() ? vehicle_id_ : s.vehicle_id);
  m.location_id = l.id;
  m.north_m = l.north_m;
  m.east_m = l.east_m;
  m.n_obs = l.n_obs;
  m.m2_nn = l.m2_nn;
  m.m2_ne = l.m2_ne;
  m.m2_ee = l.m2_ee;
  m.t_frame_s = l.t_frame_s;
  m.t_body_s = l.t_body_s;
  m.first_seen_s = l.first_seen_s;
  m.last_seen_s = l.last_seen_s;
  m.status = l.status == db::LocationStatus::confirmed  ? sar_fleet_CONFIRMED
             : l.status == db::LocationStatus::rejected ? sar_fleet_REJECTED
                                                        : sar_fleet_CANDIDATE;
  m.colour_checked = l.colour_checked;
  m.look_t_frame_s = l.look_t_frame_s;
  m.look_t_body_s = l.look_t_body_s;
  m.look_last_s = l.look_last_s;
  m.look_confirmed = l.look_confirmed;
  m.first_kept_observation_id = s.first_kept_observation_id;
  write(writers_->location, &m, "location");
}

void VehiclePublisher::publish(const BodyObservationSample& s) {
  const db::BodyObservation& o = s.observation;
  sar_fleet_BodyObservation m{};
  copy_id(m.vehicle_id, s.vehicle_id.empty() ? vehicle_id_ : s.vehicle_id);
  m.observation_id = o.id;
  m.location_id = o.location_id;
  m.frame_id = o.frame_id;
  m.t_s = o.t_s;
  m.frame_dt_s = o.frame_dt_s;
  m.north_m = o.north_m;
  m.east_m = o.east_m;
  write(writers_->body, &m, "body observation");
}

void VehiclePublisher::publish(const Confirmation& c) {
  sar_fleet_Confirmation m{};
  copy_id(m.vehicle_id, c.vehicle_id.empty() ? vehicle_id_ : c.vehicle_id);
  m.location_id = c.location_id;
  m.t_s = c.t_s;
  m.north_m = c.north_m;
  m.east_m = c.east_m;
  m.p_body = c.p_body;
  write(writers_->confirmation, &m, "confirmation");
}

void VehiclePublisher::publish(const Health& s) {
  sar_fleet_Health m{};
  copy_id(m.vehicle_id, s.vehicle_id.empty() ? vehicle_id_ : s.vehicle_id);
  std::strncpy(m.phase, s.phase.c_str(), sizeof m.phase - 1);
  m.t_s = s.t_s;
  m.frames_processed = s.frames_processed;
  m.frames_dropped = s.frames_dropped;
  m.frames_recorded = s.frames_recorded;
  m.candidates = s.candidates;
  m.bodies_confirmed = s.bodies_confirmed;
  m.locations_published = s.locations_published;
  m.body_observations_published = s.body_observations_published;
  m.detector_ms_per_frame = s.detector_ms_per_frame;
  m.detector_cpu_s = s.detector_cpu_s;
  m.dds_cpu_s = s.dds_cpu_s;
  m.landed = s.landed;
  std::strncpy(m.failure, s.failure.c_str(), sizeof m.failure - 1);
  write(writers_->health, &m, "health");
}

std::vector<Confirmation> VehiclePublisher::take_peer_confirmations(const std::set<std::string>& vehicle_ids,
                                                                   std::vector<std::string>& rejected) {
  std::vector<Confirmation> out;
  constexpr std::size_t kBatch = 64;
  for (;;) {
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(writers_->peer_reader, samples, infos, kBatch, kBatch);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto& m = *static_cast<const sar_fleet_Confirmation*>(samples[i]);
      Confirmation c{text_of(m.vehicle_id), m.location_id, m.t_s, m.north_m, m.east_m, m.p_body, -1.0};
      if (c.vehicle_id == vehicle_id_) continue;  // its own, echoed
      if (std::string why = validate(c, vehicle_ids); !why.empty()) {
        rejected.push_back(std::move(why));
      } else {
        out.push_back(std::move(c));
      }
    }
    dds_return_loan(writers_->peer_reader, samples, n);
    if (static_cast<std::size_t>(n) < kBatch) break;
  }
  return out;
}

bool VehiclePublisher::ground_complete() {
  void* samples[8] = {};
  dds_sample_info_t infos[8];
  const dds_return_t n = dds_read(writers_->ground_reader, samples, infos, 8, 8);
  bool complete = false;
  for (dds_return_t i = 0; i < n; ++i)
    if (infos[i].valid_data) complete = complete || static_cast<const sar_fleet_GroundStatus*>(samples[i])->complete;
  if (n > 0) dds_return_loan(writers_->ground_reader, samples, n);
  return complete;
}

bool VehiclePublisher::wait_for_acks(double timeout_s) {
  const dds_duration_t t = static_cast<dds_duration_t>(std::max(0.0, timeout_s) * 1e9);
  bool all = true;
  for (dds_entity_t w : {writers_->location, writers_->body, writers_->confirmation, writers_->health})
    all = dds_wait_for_acks(w, t) == DDS_RETCODE_OK && all;
  return all;
}

// --------------------------------------------------------------------------------------------
// Validation

namespace {

bool finite(std::initializer_list<double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// Positions within this of the mission origin: a search is a few km across.
constexpr double kFarthest_m = 1e6;
constexpr double kLongestTime_s = 1e7;  // about 116 days of mission clock

std::string known(const std::string& vehicle_id, const std::set<std::string>& ids) {
  if (ids.count(vehicle_id)) return {};
  return "vehicle '" + vehicle_id.substr(0, 40) + "' is not one of the mission's";
}

}  // namespace

std::string validate(const VehicleState& s, const std::set<std::string>& ids) {
  if (auto e = known(s.vehicle_id, ids); !e.empty()) return e;
  if (!finite({s.t_s, s.north_m, s.east_m, s.down_m, s.yaw_deg})) return "state of " + s.vehicle_id + ": a number is not finite";
  if (s.footprint_ne_m.size() > VehicleState::kMaxFootprintPoints) return "state of " + s.vehicle_id + ": footprint over 8 points";
  for (const auto& [n, e] : s.footprint_ne_m)
    if (!finite({n, e}) || std::abs(n) > kFarthest_m || std::abs(e) > kFarthest_m)
      return "state of " + s.vehicle_id + ": footprint corner not finite or beyond 1000 km";
  return {};
}

std::string validate(const LocationSample& s, const std::set<std::string>& ids) {
  if (auto e = known(s.vehicle_id, ids); !e.empty()) return e;
  const db::Location& l = s.location;
  const std::string who = "location " + std::to_string(l.id) + " of " + s.vehicle_id + ": ";
  if (l.id <= 0) return who + "id not positive";
  if (!finite({l.north_m, l.east_m, l.m2_nn, l.m2_ne, l.m2_ee, l.t_frame_s, l.t_body_s, l.first_seen_s, l.last_seen_s,
               l.look_t_frame_s, l.look_t_body_s, l.look_last_s}))
    return who + "a number is not finite";
  if (std::abs(l.north_m) > kFarthest_m || std::abs(l.east_m) > kFarthest_m) return who + "beyond 1000 km of the origin";
  if (l.n_obs < 1) return who + "n_obs " + std::to_string(l.n_obs) + " below 1";
  if (l.m2_nn < 0 || l.m2_ee < 0) return who + "negative scatter";
  if (l.t_frame_s < 0 || l.t_frame_s > kLongestTime_s) return who + "t_frame_s outside [0, 1e7]";
  if (l.t_body_s < 0 || l.t_body_s > l.t_frame_s + 1e-6) return who + "t_body_s outside [0, t_frame_s]";
  if (l.look_t_frame_s < 0 || l.look_t_frame_s > l.t_frame_s + 1e-6) return who + "look_t_frame_s outside [0, t_frame_s]";
  if (l.look_t_body_s < 0 || l.look_t_body_s > l.look_t_frame_s + 1e-6)
    return who + "look_t_body_s outside [0, look_t_frame_s]";
  if (l.last_seen_s < l.first_seen_s) return who + "last seen before first seen";
  if (s.first_kept_observation_id < 0) return who + "first_kept_observation_id negative";
  return {};
}

std::string validate(const BodyObservationSample& s, const std::set<std::string>& ids) {
  if (auto e = known(s.vehicle_id, ids); !e.empty()) return e;
  const db::BodyObservation& o = s.observation;
  const std::string who = "body observation " + std::to_string(o.id) + " of " + s.vehicle_id + ": ";
  if (o.id <= 0 || o.location_id <= 0 || o.frame_id <= 0) return who + "an id not positive";
  if (!finite({o.t_s, o.frame_dt_s, o.north_m, o.east_m})) return who + "a number is not finite";
  if (o.frame_dt_s < 0 || o.frame_dt_s > 60) return who + "frame_dt_s outside [0, 60]";
  if (std::abs(o.north_m) > kFarthest_m || std::abs(o.east_m) > kFarthest_m) return who + "beyond 1000 km of the origin";
  return {};
}

std::string validate(const Confirmation& s, const std::set<std::string>& ids) {
  if (auto e = known(s.vehicle_id, ids); !e.empty()) return e;
  const std::string who = "confirmation of location " + std::to_string(s.location_id) + " by " + s.vehicle_id + ": ";
  if (s.location_id <= 0) return who + "id not positive";
  if (!finite({s.t_s, s.north_m, s.east_m, s.p_body})) return who + "a number is not finite";
  if (s.p_body < 0 || s.p_body > 1) return who + "p_body outside [0, 1]";
  return {};
}

std::string validate(const Health& s, const std::set<std::string>& ids) {
  if (auto e = known(s.vehicle_id, ids); !e.empty()) return e;
  if (!finite({s.t_s, s.detector_ms_per_frame})) return "health of " + s.vehicle_id + ": a number is not finite";
  if (s.frames_processed < 0 || s.frames_dropped < 0 || s.candidates < 0 || s.bodies_confirmed < 0)
    return "health of " + s.vehicle_id + ": a negative count";
  return {};
}

// --------------------------------------------------------------------------------------------
// Ground

struct GroundSubscriber::Readers {
  // One set per vehicle, in its own partition: a sample there must name that vehicle.
  struct OfVehicle {
    std::string id;
    dds_entity_t state = 0, location = 0, body = 0, confirmation = 0, health = 0;
  };
  std::vector<OfVehicle> vehicles;
  dds_entity_t ground_writer = 0, waitset = 0;
};

namespace {
enum Topic { kState, kLocation, kBody, kConfirmation, kHealth };
}

GroundSubscriber::GroundSubscriber(Participant& p, std::set<std::string> vehicle_ids)
    : participant_(p), vehicle_ids_(std::move(vehicle_ids)), readers_(std::make_unique<Readers>()) {
  auto& h = p.handles();
  auto& r = *readers_;
  r.waitset = checked(dds_create_waitset(h.participant), "waitset");
  dds_qos_t* q = state_qos();
  r.ground_writer = checked(dds_create_writer(h.publisher({h.partition}), h.ground, q, nullptr), "ground status writer");
  dds_qos_t* lively = state_qos();
  dds_qset_liveliness(lively, DDS_LIVELINESS_MANUAL_BY_TOPIC, kHealthLease);
  dds_qos_t* fast = dds_create_qos();
  dds_qset_reliability(fast, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(fast, DDS_HISTORY_KEEP_LAST, 1);
  for (const auto& id : vehicle_ids_) {
    const dds_entity_t sub = h.subscriber({h.partition + "/" + id});
    Readers::OfVehicle v;
    v.id = id;
    v.location = checked(dds_create_reader(sub, h.location, q, nullptr), "location reader");
    v.body = checked(dds_create_reader(sub, h.body, q, nullptr), "body observation reader");
    v.confirmation = checked(dds_create_reader(sub, h.confirmation, q, nullptr), "confirmation reader");
    v.health = checked(dds_create_reader(sub, h.health, lively, nullptr), "health reader");
    v.state = checked(dds_create_reader(sub, h.state, fast, nullptr), "state reader");
    for (dds_entity_t rd : {v.state, v.location, v.body, v.confirmation, v.health}) {
      const dds_entity_t cond = checked(dds_create_readcondition(rd, DDS_ANY_STATE), "read condition");
      dds_waitset_attach(r.waitset, cond, rd);
    }
    r.vehicles.push_back(v);
  }
  dds_delete_qos(q);
  dds_delete_qos(lively);
  dds_delete_qos(fast);
}

GroundSubscriber::~GroundSubscriber() {
  auto& r = *readers_;
  if (r.waitset > 0) dds_delete(r.waitset);
  for (const auto& v : r.vehicles)
    for (dds_entity_t e : {v.state, v.location, v.body, v.confirmation, v.health})
      if (e > 0) dds_delete(e);
  if (r.ground_writer > 0) dds_delete(r.ground_writer);
}

std::string GroundSubscriber::claim(int topic, const std::string& vehicle_id, std::uint64_t writer) {
  auto [it, inserted] = claimed_.try_emplace({topic, vehicle_id}, writer);
  if (inserted || it->second == writer) return {};
  return "a second process claims vehicle '" + vehicle_id + "' (its samples are refused while the first one lives)";
}

void GroundSubscriber::release(const std::string& vehicle_id) {
  for (auto it = claimed_.begin(); it != claimed_.end();) it = it->first.second == vehicle_id ? claimed_.erase(it) : std::next(it);
}

namespace {

// Takes every sample of a reader, converting and checking each; `on_gone` for instances whose
// writers are gone.
template <typename Dds, typename Convert, typename Accept>
void take_all(dds_entity_t reader, Traffic& traffic, Convert convert, Accept accept) {
  constexpr std::size_t kBatch = 256;
  for (;;) {
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
    if (n <= 0) return;
    for (dds_return_t i = 0; i < n; ++i) {
      const auto& m = *static_cast<const Dds*>(samples[i]);
      if (infos[i].valid_data) {
        ++traffic.samples;
        traffic.bytes += static_cast<std::int64_t>(sizeof(Dds));
      }
      accept(infos[i], infos[i].valid_data ? convert(m) : decltype(convert(m)){}, m);
    }
    dds_return_loan(reader, samples, n);
    if (static_cast<std::size_t>(n) < kBatch) return;
  }
}

}  // namespace

Taken GroundSubscriber::take(double timeout_s) {
  auto& r = *readers_;
  dds_attach_t triggered[8];
  (void)dds_waitset_wait(r.waitset, triggered, 8, static_cast<dds_duration_t>(std::max(0.0, timeout_s) * 1e9));
  Taken out;
  for (const auto& v : r.vehicles) {
  const auto admit = [&](int topic, const std::string& id, const dds_sample_info_t& info, const std::string& invalid) {
    if (!invalid.empty()) {
      out.rejected.push_back(invalid);
      return false;
    }
    if (id != v.id) {
      out.rejected.push_back("a sample naming vehicle '" + id.substr(0, 40) + "' arrived in the partition of '" + v.id + "'");
      return false;
    }
    if (std::string e = claim(topic, id, info.publication_handle); !e.empty()) {
      out.rejected.push_back(std::move(e));
      return false;
    }
    return true;
  };
  take_all<sar_fleet_Health>(
      v.health, out.traffic[v.id],
      [](const sar_fleet_Health& m) {
        Health h;
        h.vehicle_id = text_of(m.vehicle_id);
        h.phase = text_of(m.phase);
        h.t_s = m.t_s;
        h.frames_processed = m.frames_processed;
        h.frames_dropped = m.frames_dropped;
        h.frames_recorded = m.frames_recorded;
        h.candidates = m.candidates;
        h.bodies_confirmed = m.bodies_confirmed;
        h.locations_published = m.locations_published;
        h.body_observations_published = m.body_observations_published;
        h.detector_ms_per_frame = m.detector_ms_per_frame;
        h.detector_cpu_s = m.detector_cpu_s;
        h.dds_cpu_s = m.dds_cpu_s;
        h.landed = m.landed;
        h.failure = text_of(m.failure);
        return h;
      },
      [&](const dds_sample_info_t& info, Health h, const sar_fleet_Health& m) {
        if (!info.valid_data) {
          // No live writer for this vehicle's health any more: its process is gone.
          if (info.instance_state == DDS_IST_NOT_ALIVE_NO_WRITERS) {
            const std::string id = text_of(m.vehicle_id);
            if (vehicle_ids_.count(id) && reported_lost_.insert(id).second) {
              out.lost.push_back(id);
              release(id);  // a restarted process may speak for it again
            }
          }
          return;
        }
        if (admit(kHealth, h.vehicle_id, info, validate(h, vehicle_ids_))) {
          last_health_[h.vehicle_id] = std::chrono::steady_clock::now();
          reported_lost_.erase(h.vehicle_id);
          out.health.push_back(std::move(h));
        }
      });
  take_all<sar_fleet_VehicleState>(
      v.state, out.traffic[v.id],
      [](const sar_fleet_VehicleState& m) {
        VehicleState s;
        s.vehicle_id = text_of(m.vehicle_id);
        s.t_s = m.t_s;
        s.north_m = m.north_m;
        s.east_m = m.east_m;
        s.down_m = m.down_m;
        s.yaw_deg = m.yaw_deg;
        for (std::size_t i = 0; i < std::min<std::size_t>(m.footprint_points, 9); ++i)
          s.footprint_ne_m.emplace_back(i < 8 ? m.footprint_north_m[i] : NAN, i < 8 ? m.footprint_east_m[i] : NAN);
        return s;
      },
      [&](const dds_sample_info_t& info, VehicleState s, const sar_fleet_VehicleState&) {
        if (info.valid_data && admit(kState, s.vehicle_id, info, validate(s, vehicle_ids_))) out.states.push_back(std::move(s));
      });
  take_all<sar_fleet_Location>(
      v.location, out.traffic[v.id],
      [](const sar_fleet_Location& m) {
        LocationSample s;
        s.vehicle_id = text_of(m.vehicle_id);
        db::Location& l = s.location;
        l.id = m.location_id;
        l.north_m = m.north_m;
        l.east_m = m.east_m;
        l.n_obs = m.n_obs;
        l.m2_nn = m.m2_nn;
        l.m2_ne = m.m2_ne;
        l.m2_ee = m.m2_ee;
        l.t_frame_s = m.t_frame_s;
        l.t_body_s = m.t_body_s;
        l.first_seen_s = m.first_seen_s;
        l.last_seen_s = m.last_seen_s;
        l.status = m.status == sar_fleet_CONFIRMED  ? db::LocationStatus::confirmed
                   : m.status == sar_fleet_REJECTED ? db::LocationStatus::rejected
                                                    : db::LocationStatus::candidate;
        l.colour_checked = m.colour_checked;
        l.look_t_frame_s = m.look_t_frame_s;
        l.look_t_body_s = m.look_t_body_s;
        l.look_last_s = m.look_last_s;
        l.look_confirmed = m.look_confirmed;
        s.first_kept_observation_id = m.first_kept_observation_id;
        return s;
      },
      [&](const dds_sample_info_t& info, LocationSample s, const sar_fleet_Location& m) {
        if (!info.valid_data) return;
        std::string invalid = validate(s, vehicle_ids_);
        if (invalid.empty() && (m.status < sar_fleet_CANDIDATE || m.status > sar_fleet_REJECTED))
          invalid = "location " + std::to_string(s.location.id) + " of " + s.vehicle_id + ": status not one of the three";
        if (admit(kLocation, s.vehicle_id, info, invalid)) out.locations.push_back(std::move(s));
      });
  take_all<sar_fleet_BodyObservation>(
      v.body, out.traffic[v.id],
      [](const sar_fleet_BodyObservation& m) {
        BodyObservationSample s;
        s.vehicle_id = text_of(m.vehicle_id);
        s.observation = {m.observation_id, m.location_id, m.frame_id, m.t_s, m.frame_dt_s, m.north_m, m.east_m};
        return s;
      },
      [&](const dds_sample_info_t& info, BodyObservationSample s, const sar_fleet_BodyObservation&) {
        if (info.valid_data && admit(kBody, s.vehicle_id, info, validate(s, vehicle_ids_)))
          out.body_observations.push_back(std::move(s));
      });
  take_all<sar_fleet_Confirmation>(
      v.confirmation, out.traffic[v.id],
      [](const sar_fleet_Confirmation& m) {
        return Confirmation{text_of(m.vehicle_id), m.location_id, m.t_s, m.north_m, m.east_m, m.p_body, -1.0};
      },
      [&](const dds_sample_info_t& info, Confirmation c, const sar_fleet_Confirmation&) {
        c.transit_s = static_cast<double>(dds_time() - info.source_timestamp) * 1e-9;
        if (info.valid_data && admit(kConfirmation, c.vehicle_id, info, validate(c, vehicle_ids_)))
          out.confirmations.push_back(std::move(c));
      });
  }
  // Liveliness as the ground sees it: a vehicle writes its health twice a second; one silent for
  // the lease has stopped (killed, hung, out of radio range), and a restarted process may take
  // its place.
  const auto now = std::chrono::steady_clock::now();
  for (const auto& [id, t] : last_health_)
    if (now - t > std::chrono::nanoseconds(kHealthLease) && reported_lost_.insert(id).second) {
      out.lost.push_back(id);
      release(id);
    }
  return out;
}

void GroundSubscriber::publish_status(bool complete, std::int64_t locations_received) {
  sar_fleet_GroundStatus m{};
  copy_id(m.station_id, "ground");
  m.complete = complete;
  m.locations_received = locations_received;
  write(readers_->ground_writer, &m, "ground status");
}

double dds_threads_cpu_s(const std::string& main_thread_name) {
  namespace fs = std::filesystem;
  const double tick_s = 1.0 / static_cast<double>(::sysconf(_SC_CLK_TCK));
  double total = 0;
  std::error_code ec;
  for (const auto& task : fs::directory_iterator("/proc/self/task", ec)) {
    std::ifstream stat(task.path() / "stat");
    std::string line;
    std::getline(stat, line);
    // pid (comm) state ... utime stime: fields 14 and 15; comm may hold blanks, so after ')'.
    const auto open = line.find('('), close = line.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    if (line.substr(open + 1, close - open - 1) == main_thread_name) continue;
    std::istringstream rest(line.substr(close + 2));
    std::string field;
    double utime = 0, stime = 0;
    for (int k = 3; k <= 15 && rest >> field; ++k) {
      if (k == 14) utime = std::stod(field);
      if (k == 15) stime = std::stod(field);
    }
    total += (utime + stime) * tick_s;
  }
  return total;
}

}  // namespace sar::fleet
