// The fleet's processes (fleet_run.hpp): a vehicle publishes its state, map, confirmations and
// health; the ground copies each vehicle's map, merges the copies with db::merge_maps' rules, and
// writes what `sar mission run` writes.
#include "fleet_run.hpp"

#include <sar/db/export.hpp>
#include <sar/fleet/map_sync.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/polygon.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include <time.h>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::set<std::string> vehicle_ids(const Mission& m) {
  std::set<std::string> ids;
  for (const auto& v : m.vehicles) ids.insert(v.spec.id);
  return ids;
}

std::optional<geo::TerrainGrid> load_terrain(const Mission& m, const geo::LocalFrame& frame) {
  if (!m.terrain) return std::nullopt;
  return geo::load_dem(m.terrain->file, frame, m.terrain->datum, m.terrain->spacing_m);
}

// At most kMaxFootprintPoints corners of a footprint ring (evenly spaced along it).
std::vector<std::pair<double, double>> corners_of(const geo::Polygon& p) {
  std::vector<std::pair<double, double>> out;
  const auto& ring = p.outer();
  if (ring.size() < 4) return out;
  const std::size_t n = ring.size() - 1;  // closed
  const std::size_t keep = std::min(n, fleet::VehicleState::kMaxFootprintPoints);
  for (std::size_t k = 0; k < keep; ++k) {
    const auto& q = ring[k * n / keep];
    out.emplace_back(q.y(), q.x());  // geo points are (east, north)
  }
  return out;
}

}  // namespace

namespace {

// A mission's name as a partition: letters, digits, _ . - (what the keys script certifies).
std::string partition_of(const std::string& mission_name) {
  std::string name = mission_name.substr(0, 60);
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
  return "sar-" + name;
}

// Vehicle ids go into partitions, certificates and 32-character DDS keys: checked before anything flies.
void check_fleet_ids(const Mission& m) {
  for (const auto& v : m.vehicles) {
    const std::string& id = v.spec.id;
    const bool plain = std::all_of(id.begin(), id.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (id.empty() || id.size() > 32 || !plain || id == "ground")
      throw InputError(m.file.string() + ": vehicle id '" + id.substr(0, 40) +
                       "': a fleet's vehicle ids are 1 to 32 letters, digits, _ or -, and not 'ground'");
  }
}

// Cyclone falls back to its defaults (every interface, multicast) for a domain its
// configuration does not name: refused, so that traffic never goes where the file said not.
void check_names_domain(const std::string& xml, int domain_id, const std::string& file) {
  static const std::regex domain_tag(R"re(<Domain\b[^>]*\b[Ii]d\s*=\s*"([^"]*)")re");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), domain_tag); it != std::sregex_iterator(); ++it) {
    const std::string id = (*it)[1].str();
    if (id == "any" || id == std::to_string(domain_id)) return;
  }
  throw InputError("--dds-config " + file + ": no <Domain Id=\"any\"> nor Id=\"" + std::to_string(domain_id) +
                   "\"; Cyclone DDS would use its defaults for domain " + std::to_string(domain_id) +
                   " (every interface, multicast)");
}

}  // namespace

fleet::Settings fleet_settings(const Mission& m, const FleetOptions& f, const std::string& identity) {
  fleet::Settings s;
  s.keys_dir = f.keys_dir;
  s.identity = identity;
  s.domain_id = f.domain_id < 0 ? 0 : f.domain_id;
  s.partition = f.partition.empty() ? partition_of(m.name) : f.partition;
  if (!f.dds_config.empty()) {
    std::error_code ec;
    if (!fs::is_regular_file(f.dds_config, ec)) throw InputError("--dds-config " + f.dds_config + ": not a file");
    if (fs::file_size(f.dds_config, ec) > (1 << 20)) throw InputError("--dds-config " + f.dds_config + ": over 1 MiB");
    std::ifstream in(f.dds_config);
    std::stringstream text;
    text << in.rdbuf();
    s.config_xml = text.str();
    if (s.config_xml.find("<CycloneDDS") == std::string::npos)
      throw InputError("--dds-config " + f.dds_config + ": not a Cyclone DDS configuration (no <CycloneDDS> element)");
    check_names_domain(s.config_xml, s.domain_id, f.dds_config);
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// Vehicle

int run_vehicle(const Mission& m, const RunOptions& options, const FleetOptions& f) {
  if (!vehicle_ids(m).count(f.vehicle)) {
    std::string known;
    for (const auto& id : vehicle_ids(m)) known += (known.empty() ? "" : ", ") + id;
    throw InputError("--vehicle '" + f.vehicle.substr(0, 40) + "': not one of the mission's vehicles (" + known + ")");
  }
  check_fleet_ids(m);
  RunOptions o = options;
  o.only_vehicle = f.vehicle;
  // A restarted vehicle goes on with its onboard map (the detector adds a flight to it) and
  // publishes it whole again; a new one needs a new or empty folder.
  std::optional<OutputFolder> folder;
  fs::path out;
  if (f.resume) {
    out = fs::absolute(o.out);
    const fs::path onboard = out / onboard_map_name(f.vehicle);
    if (!fs::is_regular_file(onboard)) throw InputError("--resume: " + onboard.string() + " is not there to resume from");
    const db::Database before = db::Database::open_existing(onboard, {.read_only = true});
    // All of it now, before a flight is added to it: a damaged row found in flight would end the
    // detector's thread with the map already changed.
    before.verify();
    const std::string flown_by = before.query_text("SELECT COALESCE(group_concat(DISTINCT vehicle_id), '') FROM flights");
    if (!flown_by.empty() && flown_by != f.vehicle)
      throw InputError("--resume: " + onboard.string() + " is the map of '" + flown_by.substr(0, 80) + "', not of '" +
                       f.vehicle + "'");
  } else {
    folder.emplace(o.out);
    out = folder->dir();
  }
  const geo::LocalFrame frame(m.origin);
  MissionLog log(out / (f.resume ? "mission-resumed.log" : "mission.log"), o.quiet, ::isatty(STDERR_FILENO) != 0);
  VehicleRun platform_events;
  platform_events.id = "platform";
  platform_events.log = &log;
  // DDS first: a configuration that does not work costs nothing else.
  const fleet::Settings settings = fleet_settings(m, f, f.vehicle);
  fleet::Participant participant(settings);
  std::optional<fleet::VehiclePublisher> maybe_publisher;
  try {
    maybe_publisher.emplace(participant, f.vehicle);
  } catch (const RuntimeFault& e) {
    if (f.keys_dir.empty()) throw;
    throw InputError("--keys " + f.keys_dir + ": the permissions there do not let '" + f.vehicle + "' publish in partition " +
                     settings.partition + "/" + f.vehicle + " (keys made for another partition, domain or vehicle?): " + e.what());
  }
  fleet::VehiclePublisher& publisher = *maybe_publisher;

  Plugins plugins = load_plugins(m, o, &platform_events);
  const std::optional<planning::ScanPlan> scan = plan(m, plugins, out);
  const std::optional<geo::TerrainGrid> terrain = load_terrain(m, frame);
  write_mission_files(m, out, frame, m.basemap);  // the detector reads excluded.geojson
  auto runs = add_vehicles(m, scan, plugins, out, o, log, frame, terrain ? &*terrain : nullptr);
  if (runs.empty()) {  // add_vehicles logged why: this vehicle stays on the ground
    if (folder) folder->keep();
    return 0;
  }
  if (folder) folder->keep();
  VehicleRun& run = *runs.front();
  if (f.resume) {
    // The frames the map has are flown: the detector goes on after the last of them.
    const db::Database before = db::Database::open_existing(out / onboard_map_name(run.id), {.read_only = true});
    const std::string last = before.query_text("SELECT COALESCE(MAX(t_s), '') FROM frames");
    run.resume_after_s = last.empty() ? -1e300 : std::stod(last);
    log.line(0, run.id,
             "resuming after t = " + geo::format_number(run.resume_after_s) + " s of the mission clock");
  }
  fleet::MapPublisher map(out / onboard_map_name(run.id), publisher);

  // What DDS costs this vehicle: its own threads, and the publishing calls on the flight's thread
  // (reading the map's changes included).
  const std::string program_thread_name = [] {
    std::ifstream comm("/proc/self/comm");
    std::string name;
    std::getline(comm, name);
    return name;
  }();
  double publishing_cpu_s = 0;
  const auto thread_cpu_s = [] {
    timespec t{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  };
  const auto health = [&](bool landed) {
    fleet::Health h;
    h.vehicle_id = run.id;
    h.phase = to_string(run.phase.load());
    h.t_s = run.sim_t_s;
    h.frames_processed = run.frames_processed;
    h.frames_dropped = run.frames_dropped;
    h.frames_recorded = run.frames_recorded;
    h.candidates = run.candidates;
    h.bodies_confirmed = run.confirmed;
    h.locations_published = map.locations_published();
    h.body_observations_published = map.body_observations_published();
    h.detector_ms_per_frame = run.frames_processed ? run.detector_ms / static_cast<double>(run.frames_processed) : 0.0;
    h.detector_cpu_s = run.detector_ms / 1000.0;
    h.dds_cpu_s = fleet::dds_threads_cpu_s(program_thread_name) + publishing_cpu_s;
    h.landed = landed;
    h.failure = run.platform_failure.empty() ? run.detector_failure : run.platform_failure;
    publisher.publish(h);
  };
  // The other vehicles' confirmed bodies, kept in this map as theirs (db peer_bodies): known on
  // board, never counted as this vehicle's.
  std::optional<db::Database> peer_map;
  const std::set<std::string> fleet_ids = vehicle_ids(m);
  long peers_kept = 0;
  const auto keep_peer_bodies = [&] {
    std::vector<std::string> refused;
    const auto bodies = publisher.take_peer_confirmations(fleet_ids, refused);
    for (const auto& why : refused) log.line(run.sim_t_s, run.id, "refused a peer's confirmation: " + why);
    if (bodies.empty()) return;
    if (!peer_map) peer_map.emplace(db::Database::open_existing(out / onboard_map_name(run.id)));
    for (const auto& c : bodies) {
      peer_map->store_peer_body({c.vehicle_id, c.location_id, c.north_m, c.east_m, c.t_s, c.p_body});
      log.line(run.sim_t_s, run.id, "kept " + c.vehicle_id + "'s body " + std::to_string(c.location_id));
      ++peers_kept;
    }
  };
  // What goes out during the flight, paced on the mission clock (state 4 Hz, map 2 Hz) and the
  // wall clock (health, which keeps the vehicle's liveliness, 2 Hz).
  constexpr double kStatePeriod_s = 0.25, kMapPeriod_s = 0.5, kHealthPeriod_s = 0.5;
  double last_state_s = -1e300, last_map_s = -1e300;
  auto last_health = Clock::now() - std::chrono::hours(1);
  run.on_frame = [&](const sar_frame& fr) {
    const double cpu0_s = thread_cpu_s();
    const double t = fr.state.t_s;
    if (t - last_state_s >= kStatePeriod_s) {
      fleet::VehicleState s;
      s.vehicle_id = run.id;
      s.t_s = t;
      s.north_m = fr.state.north_m;
      s.east_m = fr.state.east_m;
      s.down_m = fr.state.down_m;
      s.yaw_deg = fr.state.yaw_rad * 180.0 / M_PI;
      if (!run.covered.empty()) s.footprint_ne_m = corners_of(run.covered.back());
      publisher.publish(s);
      last_state_s = t;
    }
    if (t - last_map_s >= kMapPeriod_s) {
      map.publish_changes();
      keep_peer_bodies();
      last_map_s = t;
    }
    if (seconds_since(last_health) >= kHealthPeriod_s) {
      health(false);
      log.flush();  // on record as it happens: a killed process leaves its log
      last_health = Clock::now();
    }
    publishing_cpu_s += thread_cpu_s() - cpu0_s;
  };
  run.on_confirmed = [&](const sar_event& e) {
    const double cpu0_s = thread_cpu_s();
    publisher.publish(fleet::Confirmation{run.id, e.location_id, e.t_s, e.north_m, e.east_m, e.p_body});
    publishing_cpu_s += thread_cpu_s() - cpu0_s;
  };
  health(false);
  (void)fly(runs, *plugins.platform, o);
  keep_peer_bodies();
  peer_map.reset();
  map.close();  // no other connection: the detector's close leaves the map one file
  (void)close_maps(runs, out, log);  // the detector's last commit; the map is final
  map.publish_changes();
  map.close();
  health(true);
  log.line(run.sim_t_s, run.id,
           "landed: " + std::to_string(map.locations_published()) + " locations, " +
               std::to_string(map.body_observations_published()) + " body observations published");
  // The map stays on offer (transient-local) until the ground has written the mission's outputs.
  const auto landed = Clock::now();
  while (!publisher.ground_complete() && seconds_since(landed) < f.linger_s) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    health(true);
  }
  const bool acknowledged = publisher.wait_for_acks(5.0);
  (void)acknowledged;
  log.line(run.sim_t_s, run.id,
           publisher.ground_complete()
               ? "the ground station has the map"
               : "no ground station said it finished within --linger; the onboard map is in " + out.string());
  log.flush();
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Ground

namespace {

struct GroundVehicle {
  std::unique_ptr<fleet::MapCopy> copy;
  fleet::Health health;
  fleet::Traffic traffic;
  std::optional<Clock::time_point> first_heard, last_heard;
  bool heard = false, landed = false, lost = false;
  int times_lost = 0;
  double last_track_s = -1e300, last_cover_s = -1e300;
  [[nodiscard]] bool has_whole_map() const {
    return landed && copy->locations() >= health.locations_published &&
           copy->body_observations() >= health.body_observations_published && copy->pending() == 0;
  }
};

// Median and p99 (nearest rank) of a set of durations; null without any.
nlohmann::json percentiles(std::vector<double> v) {
  if (v.empty()) return {{"median", nullptr}, {"p99", nullptr}, {"count", 0}};
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<std::size_t>(k, 1, v.size()) - 1];
  };
  return {{"median", rank(0.5)}, {"p99", rank(0.99)}, {"max", v.back()}, {"count", v.size()}};
}

}  // namespace

int run_ground(const Mission& m, const RunOptions& o, const FleetOptions& f, OutputFolder& folder,
               const std::function<void()>& on_listening, const std::function<std::set<std::string>()>& gone) {
  const auto wall0 = Clock::now();
  check_fleet_ids(m);
  const fs::path& out = folder.dir();
  const geo::LocalFrame frame(m.origin);
  MissionLog log(out / "mission.log", o.quiet, ::isatty(STDERR_FILENO) != 0);
  VehicleRun platform_events;
  platform_events.id = "platform";
  platform_events.log = &log;
  const fs::path basemap = resolve_basemap(m, o);
  fleet::Participant participant(fleet_settings(m, f, "ground"));
  fleet::GroundSubscriber subscriber(participant, vehicle_ids(m));
  // The platform plugin gives the plan's inputs and, in the simulator, the truth to evaluate.
  Plugins plugins = load_plugins(m, o, &platform_events);
  const std::optional<planning::ScanPlan> scan = plan(m, plugins, out);
  {
    const std::optional<geo::TerrainGrid> terrain = load_terrain(m, frame);
    refuse_homes_off_terrain(m, plugins, frame, terrain ? &*terrain : nullptr);
  }
  warn_before_flight(m, plugins, log, "ground", o.quiet, platform_events.notes);
  write_mission_files(m, out, frame, basemap);
  folder.keep();

  std::map<std::string, GroundVehicle> fleet;
  std::vector<std::unique_ptr<VehicleRun>> runs;  // what finish_run reports of each vehicle
  for (std::size_t i = 0; i < m.vehicles.size(); ++i) {
    const MissionVehicle& v = m.vehicles[i];
    if (scan && scan->vehicles[i].route.segments.empty()) {  // its process ends at once (run_vehicle)
      log.line(0, v.spec.id, "no scan lines (the vehicles nearer the area fly them): stays on the ground");
      continue;
    }
    GroundVehicle& g = fleet[v.spec.id];
    g.copy = std::make_unique<fleet::MapCopy>(out / onboard_map_name(v.spec.id), m.origin, v.spec.id, m.name);
    auto r = std::make_unique<VehicleRun>();
    r->id = v.spec.id;
    r->log = &log;
    runs.push_back(std::move(r));
  }
  const auto run_of = [&](const std::string& id) -> VehicleRun& {
    for (auto& r : runs)
      if (r->id == id) return *r;
    throw InternalError("ground: no run for " + id);
  };
  log.line(0, "ground",
           "listening for " + std::to_string(fleet.size()) + " vehicles (partition " +
               fleet_settings(m, f, "ground").partition +
               (f.keys_dir.empty() ? ", no DDS Security)"
                                   : ", DDS Security with the keys in " + f.keys_dir + ")"));
  if (on_listening) on_listening();
  const auto fly0 = Clock::now();
  auto last_heard = Clock::now(), last_live = Clock::now() - std::chrono::hours(1);
  long rejected = 0, confirmations = 0;
  std::vector<double> transit_s;  // each confirmation's, from its writing to its taking
  bool live_stale = false;
  double sim_t_s = 0;
  const auto all_done = [&] {
    return std::all_of(fleet.begin(), fleet.end(), [](const auto& kv) { return kv.second.lost || kv.second.has_whole_map(); });
  };
  while (!all_done()) {
    fleet::Taken t = subscriber.take(0.25);
    if (!t.states.empty() || !t.locations.empty() || !t.health.empty() || !t.body_observations.empty())
      last_heard = Clock::now();
    for (const auto& [id, tr] : t.traffic) {
      if (!fleet.count(id)) continue;  // a vehicle that stays on the ground (or of another plan)
      GroundVehicle& g = fleet[id];
      g.traffic.samples += tr.samples;
      g.traffic.bytes += tr.bytes;
      if (tr.samples > 0) {
        if (!g.first_heard) g.first_heard = Clock::now();
        g.last_heard = Clock::now();
      }
    }
    for (const auto& why : t.rejected) {
      if (++rejected <= 100) log.line(sim_t_s, "ground", "refused a sample: " + why);
    }
    for (const auto& h : t.health) {
      if (!fleet.count(h.vehicle_id)) continue;  // not a vehicle of this plan's flight
      GroundVehicle& g = fleet[h.vehicle_id];
      if (g.lost) log.line(h.t_s, h.vehicle_id, "heard again (restarted): resuming from its onboard map");
      g.lost = false;
      if (!g.heard) log.line(h.t_s, h.vehicle_id, "joined (" + h.phase + ")");
      g.heard = true;
      if (h.landed && !g.landed) log.line(h.t_s, h.vehicle_id, "landed: " + std::to_string(h.locations_published) + " locations");
      g.landed = h.landed;
      g.health = h;
      sim_t_s = std::max(sim_t_s, h.t_s);
      VehicleRun& r = run_of(h.vehicle_id);
      r.frames_processed = h.frames_processed;
      r.frames_dropped = h.frames_dropped;
      r.frames_recorded = h.frames_recorded;
      r.confirmed = h.bodies_confirmed;
      r.candidates = h.candidates;
      r.sim_t_s = h.t_s;
      r.detector_ms = h.detector_ms_per_frame * static_cast<double>(h.frames_processed);
      r.platform_failure = h.failure;
    }
    for (const auto& id : t.lost) {
      if (!fleet.count(id)) continue;
      GroundVehicle& g = fleet[id];
      if (g.has_whole_map() || g.lost) continue;
      g.lost = true;
      ++g.times_lost;
      log.line(sim_t_s, id, "LOST: its process stopped asserting liveliness before it landed");
    }
    if (gone)
      for (const auto& id : gone()) {
        auto it = fleet.find(id);
        if (it == fleet.end() || it->second.lost || it->second.has_whole_map()) continue;
        // Its process has ended: what it published has arrived or never will; a moment for the rest.
        if (!it->second.landed || seconds_since(last_heard) > 2.0) {
          it->second.lost = true;
          ++it->second.times_lost;
          log.line(sim_t_s, id, "LOST: its process ended before its whole map arrived");
        }
      }
    for (const auto& s : t.states) {
      if (!fleet.count(s.vehicle_id)) continue;
      VehicleRun& r = run_of(s.vehicle_id);
      if (s.t_s - fleet[s.vehicle_id].last_track_s >= 1.0) {
        r.track_ne_m.emplace_back(s.north_m, s.east_m);
        fleet[s.vehicle_id].last_track_s = s.t_s;
      }
      if (s.footprint_ne_m.size() >= 3 && s.t_s - fleet[s.vehicle_id].last_cover_s >= 0.5) {
        geo::Polygon p;
        for (const auto& [n, e] : s.footprint_ne_m) p.outer().emplace_back(e, n);
        p.outer().push_back(p.outer().front());
        boost::geometry::correct(p);
        if (geo::area_m2(p) >= 1.0) r.covered.push_back(std::move(p));
        fleet[s.vehicle_id].last_cover_s = s.t_s;
      }
    }
    std::map<std::string, std::pair<std::vector<const fleet::LocationSample*>, std::vector<const fleet::BodyObservationSample*>>> batch;
    for (const auto& l : t.locations) batch[l.vehicle_id].first.push_back(&l);
    for (const auto& b : t.body_observations) batch[b.vehicle_id].second.push_back(&b);
    for (const auto& [id, samples] : batch)
      if (fleet.count(id)) fleet[id].copy->apply(samples.first, samples.second);
    for (const auto& c : t.confirmations) {
      ++confirmations;
      if (c.transit_s >= 0) transit_s.push_back(c.transit_s);
      live_stale = true;
      const geo::Geodetic g = frame.to_geodetic({c.north_m, c.east_m, 0.0});
      char text[200];
      std::snprintf(text, sizeof text, "body confirmed: location %lld at %.6f, %.6f (p_body %.2f)",
                    static_cast<long long>(c.location_id), g.lat_deg, g.lon_deg, c.p_body);
      log.line(c.t_s, c.vehicle_id, text);
    }
    // The merged map, live: the copies merged by the landed rules after each new confirmation
    // (at most every 2 s), its bodies in live-bodies.geojson.
    if (live_stale && seconds_since(last_live) >= 2.0) {
      try {
        std::vector<fs::path> maps;
        for (auto& [id, g] : fleet) maps.push_back(g.copy->checkpointed_file());
        const fs::path live = out / "live.sqlite";
        std::error_code ec;
        fs::remove(live, ec);
        db::merge_maps(maps, live, m.saliency_rule);
        const db::Database merged = db::Database::open_existing(live, {.read_only = true});
        const auto bodies = merged.locations(db::LocationStatus::confirmed);
        db::write_text(out / "live-bodies.geojson", db::to_geojson(bodies, merged.frame()));
      } catch (const std::exception& e) {
        log.line(sim_t_s, "ground", std::string("live map not merged: ") + e.what());
      }
      live_stale = false;
      last_live = Clock::now();
    }
    log.flush();  // each confirmation and loss is on record the moment it arrives
    if (seconds_since(last_heard) > f.silence_s) {
      for (auto& [id, g] : fleet)
        if (!g.lost && !g.has_whole_map()) {
          g.lost = true;
          ++g.times_lost;
          log.line(sim_t_s, id, std::string("LOST: ") + (g.heard ? "not heard" : "never heard") + " for " +
                                    std::to_string(static_cast<int>(f.silence_s)) + " s (--silence)");
        }
    }
  }
  const double fly_wall_s = seconds_since(fly0);
  std::vector<fs::path> maps;
  nlohmann::json fleet_report = nlohmann::json::object();
  for (auto& [id, g] : fleet) {
    g.copy->close();
    maps.push_back(g.copy->file());
    const double heard_s = g.first_heard && g.last_heard ? std::chrono::duration<double>(*g.last_heard - *g.first_heard).count() : 0.0;
    fleet_report[id] = {{"landed", g.landed && !g.lost},
                        {"samples", g.traffic.samples},
                        {"payload_bytes", g.traffic.bytes},
                        {"samples_per_s", heard_s > 0 ? static_cast<double>(g.traffic.samples) / heard_s : 0.0},
                        {"payload_bytes_per_s", heard_s > 0 ? static_cast<double>(g.traffic.bytes) / heard_s : 0.0},
                        {"dds_cpu_s", g.health.dds_cpu_s},
                        {"detector_cpu_s", g.health.detector_cpu_s},
                        {"lost", g.lost},
                        {"heard", g.heard},
                        {"times_lost", g.times_lost},
                        {"locations_received", g.copy->locations()},
                        {"body_observations_received", g.copy->body_observations()}};
  }
  merge(maps, m, out);
  for (auto& [id, g] : fleet)
    if (g.lost) run_of(id).platform_failure = g.heard ? "lost (see mission.log)" : "never heard";
  RunOptions report_options = o;
  report_options.command = o.command;
  nlohmann::json notes = platform_events.notes;
  const int rc = finish_run(m, report_options, out, plugins, scan, runs, log, notes, {wall0, fly0, fly_wall_s},
                            {{"fleet", {{"vehicles", fleet_report}, {"samples_refused", rejected},
                                        {"confirmations_received", confirmations},
                                        {"confirmation_transit_s", percentiles(transit_s)}}}});
  std::int64_t received = 0;
  for (auto& [id, g] : fleet) received += g.copy->locations();
  subscriber.publish_status(true, received);
  if (std::none_of(fleet.begin(), fleet.end(), [](const auto& kv) { return kv.second.heard; })) {
    std::fprintf(stderr, "sar: no vehicle was heard (partition %s, domain %d) within --silence %.0f s; the outputs hold no map\n",
                 fleet_settings(m, f, "ground").partition.c_str(), fleet_settings(m, f, "ground").domain_id, f.silence_s);
    return 1;
  }
  return rc;
}

// ---------------------------------------------------------------------------------------------
// --processes

namespace {

// The vehicle processes of a --processes run; whatever happens, none outlives it.
class Children {
 public:
  ~Children() {
    for (auto& [pid, id] : running_) ::kill(pid, SIGKILL);
    for (auto& [pid, id] : running_) ::waitpid(pid, nullptr, 0);
  }
  void spawn(const std::string& id, const std::vector<std::string>& args, const fs::path& log_file) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) throw RuntimeFault("--processes: fork failed for " + id);
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // the supervisor gone, so is the vehicle
      const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
        ::close(fd);
      }
      // This very binary, even if a build has replaced the file since: one fleet, one version.
      ::execv("/proc/self/exe", argv.data());
      ::_exit(127);
    }
    running_[pid] = id;
  }
  /// Reaps the processes that have ended. @return every vehicle whose process has ended so far.
  std::set<std::string> ended() {
    for (auto it = running_.begin(); it != running_.end();) {
      int status = 0;
      if (::waitpid(it->first, &status, WNOHANG) == it->first) {
        exit_codes_[it->second] = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        it = running_.erase(it);
      } else {
        ++it;
      }
    }
    std::set<std::string> out;
    for (const auto& [id, code] : exit_codes_) out.insert(id);
    return out;
  }
  /// Waits for every process up to timeout_s, then ends the rest.
  void wait_all(double timeout_s) {
    const auto t0 = Clock::now();
    while (!running_.empty() && seconds_since(t0) < timeout_s) {
      (void)ended();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    for (auto& [pid, id] : running_) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
      exit_codes_[id] = 128 + SIGKILL;
    }
    running_.clear();
  }
  [[nodiscard]] const std::map<std::string, int>& exit_codes() const { return exit_codes_; }

 private:
  std::map<pid_t, std::string> running_;
  std::map<std::string, int> exit_codes_;
};

std::string self_binary() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw RuntimeFault("--processes: cannot find this program (/proc/self/exe: " + ec.message() + ")");
  return p.string();
}

}  // namespace

int run_processes(const Mission& m, const RunOptions& o, const FleetOptions& f) {
  if (m.file.empty()) throw InputError("--processes: the vehicle processes read the mission from its file");
  OutputFolder folder(o.out);
  const fs::path& out = folder.dir();
  FleetOptions fo = f;
  // This run's own partition: two runs on one machine (tests side by side) never mix.
  check_fleet_ids(m);
  std::random_device rd;
  if (fo.partition.empty()) fo.partition = partition_of(m.name) + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000);
  // A domain of its own too: secured runs side by side on one machine would otherwise try each
  // other's handshakes (and log every failure).
  if (fo.domain_id < 0) fo.domain_id = 1 + static_cast<int>(rd() % fleet::kMaxSecureDomainId);
  fs::create_directories(out / "vehicles");
  if (fo.dds_config.empty()) {
    fo.dds_config = (out / "vehicles" / "cyclonedds.xml").string();
    db::write_text(fo.dds_config, fleet::loopback_config() + "\n");
  }
  // DDS Security by default: a test CA, each vehicle allowed to write only in its own partition.
  if (!fo.insecure && fo.keys_dir.empty()) {
    std::vector<std::string> ids;
    for (const auto& v : m.vehicles) ids.push_back(v.spec.id);
    fo.keys_dir = (out / "vehicles" / "keys").string();
    fleet::make_test_keys(fo.keys_dir, fo.domain_id, fo.partition, ids);
  }
  const std::string self = self_binary();
  Children children;
  const auto start_vehicles = [&] {
    for (const auto& v : m.vehicles) {
      std::vector<std::string> args = {self, "vehicle", "run", m.file.string(), "--vehicle", v.spec.id,
                                       "--out", (out / "vehicles" / v.spec.id).string(), "--quiet",
                                       "--domain", std::to_string(fo.domain_id), "--partition", fo.partition,
                                       "--dds-config", fo.dds_config};
      if (!fo.keys_dir.empty()) args.insert(args.end(), {"--keys", fo.keys_dir});
      if (o.seed) args.insert(args.end(), {"--seed", std::to_string(*o.seed)});
      if (o.realtime) args.push_back("--realtime");
      children.spawn(v.spec.id, args, out / "vehicles" / (v.spec.id + ".log"));
    }
  };
  RunOptions go = o;
  go.command = "mission run --processes";
  const int rc = run_ground(m, go, fo, folder, start_vehicles, [&] { return children.ended(); });
  children.wait_all(30.0);
  int worst = 0;
  for (const auto& [id, code] : children.exit_codes())
    if (code != 0) {
      std::fprintf(stderr, "vehicle %s: its process ended with %d (log: %s)\n", id.c_str(), code,
                   (out / "vehicles" / (id + ".log")).c_str());
      worst = code;
    }
  return rc != 0 ? rc : (worst != 0 ? 1 : 0);
}

void add_fleet_options(CLI::App* cmd, FleetOptions& f) {
  const CLI::Validator decimal(
      [](std::string& v) {
        return std::regex_match(v, std::regex("0|[1-9][0-9]{0,2}"))
                   ? std::string()
                   : "a decimal number, 0 to " + std::to_string(fleet::kMaxDomainId);
      },
      "DECIMAL");
  cmd->add_option("--domain", f.domain_id, "DDS domain id (default 0; --processes: one of the run's own)")
      ->check(decimal & CLI::Range(0, fleet::kMaxDomainId));
  cmd->add_option("--partition", f.partition, "DDS partition of this mission (default: sar-<mission name>)");
  cmd->add_option("--keys", f.keys_dir,
                  "DDS Security: the folder scripts/fleet-keys wrote (certificates, signed permissions and governance)");
  cmd->add_option("--dds-config", f.dds_config,
                  "Cyclone DDS XML configuration file (default: loopback only, multicast off; docs/fleet.md)");
}

}  // namespace sar::executive
