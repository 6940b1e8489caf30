// The stages of a run (mission_run.hpp): a live mission, a replayed one and a post-flight
// detection are the same stages over different platforms.
#include "mission_run.hpp"
#include "cot_sender.hpp"

#include "delivery_bodies.hpp"

#include <sar/db/database.hpp>
#include <sar/db/export.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/polygon_file.hpp>
#include <sar/planning/plan_files.hpp>
#include <sar/report/map_picture.hpp>

#include <malloc.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <thread>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

void write_json(const fs::path& file, const nlohmann::json& j) { db::write_text(file, j.dump(2) + "\n"); }

nlohmann::json truth_geojson(const std::vector<PlatformInstance::TruthBody>& bodies) {
  nlohmann::json features = nlohmann::json::array();
  for (const auto& b : bodies)
    features.push_back({{"type", "Feature"},
                        {"properties", {{"id", b.id}, {"kind", b.dummy ? "dummy" : "person"}}},
                        {"geometry", {{"type", "Point"}, {"coordinates", {geo::round_deg(b.lon_deg), geo::round_deg(b.lat_deg)}}}}});
  return {{"type", "FeatureCollection"}, {"features", features}};
}

nlohmann::json origin_json(const geo::Geodetic& g) { return {{"lat", g.lat_deg}, {"lon", g.lon_deg}, {"alt_m", g.alt_m}}; }

// The ground the cameras covered: the footprints rasterised at a resolution that keeps the
// raster under 4000 px a side, its area and its outline (local metres).
struct Covered {
  double area_m2 = 0;
  geo::MultiPolygon outline;
};

Covered covered_ground(const std::vector<std::unique_ptr<VehicleRun>>& vehicles) {
  Covered out;
  geo::Box box;
  bool any = false;
  for (const auto& v : vehicles)
    for (const auto& p : v->covered) {
      if (p.outer().size() < 4) continue;
      const geo::Box b = geo::bounding_box(p);
      if (!any) box = b;
      boost::geometry::expand(box, b);
      any = true;
    }
  if (!any) return out;
  const double w_m = box.max_corner().x() - box.min_corner().x(), h_m = box.max_corner().y() - box.min_corner().y();
  const double cell_m = std::max({0.25, w_m / 4000.0, h_m / 4000.0});
  const int cols = static_cast<int>(std::ceil(w_m / cell_m)) + 2, rows = static_cast<int>(std::ceil(h_m / cell_m)) + 2;
  cv::Mat raster = cv::Mat::zeros(rows, cols, CV_8UC1);
  auto px = [&](const geo::PointEN& q) {
    return cv::Point(static_cast<int>(std::lround((q.x() - box.min_corner().x()) / cell_m)) + 1,
                     static_cast<int>(std::lround((box.max_corner().y() - q.y()) / cell_m)) + 1);
  };
  for (const auto& v : vehicles)
    for (const auto& p : v->covered) {
      std::vector<cv::Point> ring;
      for (const auto& q : p.outer()) ring.push_back(px(q));
      if (ring.size() >= 3) cv::fillPoly(raster, std::vector<std::vector<cv::Point>>{ring}, cv::Scalar(255));
    }
  out.area_m2 = cv::countNonZero(raster) * cell_m * cell_m;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(raster, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  for (const auto& c : contours) {
    std::vector<cv::Point> simple;
    cv::approxPolyDP(c, simple, 1.5, true);
    if (simple.size() < 3) continue;
    geo::Polygon poly;
    for (const auto& q : simple)
      poly.outer().emplace_back(box.min_corner().x() + (q.x - 1) * cell_m, box.max_corner().y() - (q.y - 1) * cell_m);
    poly.outer().push_back(poly.outer().front());
    boost::geometry::correct(poly);
    out.outline.push_back(poly);
  }
  return out;
}

// search-area.kml: the area and the excluded regions, for Google Earth.
void write_area_kml(const fs::path& file, const Mission& m, const geo::LocalFrame& frame) {
  std::vector<geo::NamedShape> shapes;
  if (!m.area.empty()) shapes.push_back({"search area", "", m.area});
  for (const auto& f : geo::parse_polygon_features(m.excluded_geojson.dump(), "excluded regions", frame))
    shapes.push_back({f.properties.contains("name") && f.properties["name"].is_string() ? f.properties["name"].get<std::string>()
                                                                                     : "excluded region",
                      geo::kind_of(f), f.shape});
  db::write_text(file, geo::kml_of(shapes, frame, m.name + " search area"));
}

// track.geojson: each vehicle's measured track and the ground the cameras covered.
nlohmann::json track_geojson(const std::vector<std::unique_ptr<VehicleRun>>& vehicles, const Covered& covered,
                             const geo::LocalFrame& frame) {
  auto lon_lat = [&](double n, double e) {
    const geo::Geodetic g = frame.to_geodetic({n, e, 0.0});
    return nlohmann::json::array({geo::round_deg(g.lon_deg), geo::round_deg(g.lat_deg)});
  };
  nlohmann::json features = nlohmann::json::array();
  for (const auto& v : vehicles) {
    nlohmann::json line = nlohmann::json::array();
    for (const auto& q : v->track_ne_m)
      if (q.allFinite()) line.push_back(lon_lat(q.x(), q.y()));
    if (line.size() >= 2)
      features.push_back({{"type", "Feature"},
                          {"properties", {{"kind", "track"}, {"vehicle", v->id}}},
                          {"geometry", {{"type", "LineString"}, {"coordinates", line}}}});
  }
  if (!covered.outline.empty()) {
    nlohmann::json geometry = geo::polygon_geometry(covered.outline, frame);  // RFC 7946 rings, holes kept
    if (geometry["type"] == "Polygon") geometry = {{"type", "MultiPolygon"}, {"coordinates", {geometry["coordinates"]}}};
    features.push_back({{"type", "Feature"},
                        {"properties", {{"kind", "covered"}, {"area_m2", covered.area_m2}}},
                        {"geometry", geometry}});
  }
  return {{"type", "FeatureCollection"}, {"features", features}};
}

void print_summary(const nlohmann::json& report, const nlohmann::json& vehicles, const fs::path& out,
                   const RunOptions& o, std::size_t vehicle_count) {
  std::printf("\n%-10s %10s %10s %9s %10s %9s\n", "vehicle", "processed", "dropped", "bodies", "detector", "flight");
  for (const auto& v : vehicles)
    std::printf("%-10s %10ld %10ld %9ld %10s %8.0fs\n", v["id"].get<std::string>().c_str(), v["frames_processed"].get<long>(),
                v["frames_dropped"].get<long>(), v["bodies_confirmed_onboard"].get<long>(),
                v["detector"].get<std::string>().c_str(), v["flight_s"].get<double>());
  if (report.contains("true_positives")) {
    const auto& g = report["geolocation"];
    std::printf("\nfound %d of %d bodies, %d false positives, %d missed\n", report["true_positives"].get<int>(),
                report["bodies_truth"].get<int>(), report["false_positives"].get<int>(), report["missed"].get<int>());
    if (!g["mean_m"].is_null())
      std::printf("geolocation error: mean %.2f m, median %.2f m, p95 %.2f m, max %.2f m; bias N %+.2f E %+.2f m; spread %.2f m\n",
                  g["mean_m"].get<double>(), g["median_m"].get<double>(), g["p95_m"].get<double>(),
                  g["max_m"].get<double>(), g["bias_north_m"].get<double>(), g["bias_east_m"].get<double>(),
                  g["spread_m"].get<double>());
  } else {
    std::printf("\n%d bodies confirmed over %.3f km2 covered\n", report["bodies_confirmed"].get<int>(),
                report["covered_km2"].get<double>());
  }
  std::printf("%ld frame pairs processed (%ld dropped) in %.1f s wall: %.0f Hz; %.0f s of flight\n",
              report["frames_processed"].get<long>(), report["frames_dropped"].get<long>(),
              report["wall_s"].get<double>(), report["processing_hz"].get<double>(), report["sim_time_s"].get<double>());
  std::printf("outputs in %s\n", out.string().c_str());
  if (!o.beside_paper || !report.contains("true_positives")) return;
  // Rudol & Doherty 2008, the flight test this mission simulates (../shared/docs/PAPER-NOTES.md).
  const auto& g = report["geolocation"];
  auto num = [](const nlohmann::json& v) { return v.is_null() ? NAN : v.get<double>(); };
  std::printf("\n%-18s %-22s %s\n", "", "paper (2008)", "this run");
  std::printf("%-18s %-22s %d/%d\n", "bodies found", "11/11", report["true_positives"].get<int>(),
              report["bodies_truth"].get<int>());
  std::printf("%-18s %-22s %d\n", "false positives", "3", report["false_positives"].get<int>());
  std::printf("%-18s %-22s %.1f m (north %+.1f, east %+.1f)\n", "position bias", "about 2 m", num(g["bias_m"]),
              num(g["bias_north_m"]), num(g["bias_east_m"]));
  std::printf("%-18s %-22s %.1f m\n", "position spread", "about 2.5 m", num(g["spread_m"]));
  std::printf("%-18s %-22s %.1f m / %.1f m\n", "error p95 / max", "-", num(g["p95_m"]), num(g["max_m"]));
  std::printf("%-18s %-22s %.0f Hz through detection, %zu vehicles\n", "frame rate", "25 Hz per vehicle",
              report["processing_hz"].get<double>(), vehicle_count);
  std::printf("%-18s %-22s %.0f s wall for %.0f s of flight\n", "time", "about 10 min flight",
              report["wall_s"].get<double>(), report["sim_time_s"].get<double>());
}

}  // namespace

OutputFolder::OutputFolder(const std::string& path) {
  if (path.empty()) throw InputError("--out: an empty folder name");
  dir_ = fs::absolute(path);
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) throw InputError(dir_.string() + ": a file, not a folder");
  if (fs::exists(dir_, ec) && !fs::is_empty(dir_, ec))
    throw InputError(dir_.string() + ": exists and is not an empty directory (outputs of an earlier run?)");
  created_ = !fs::exists(dir_, ec);
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(dir_.string() + ": cannot create the output folder (" + ec.message() + ")");
}

OutputFolder::~OutputFolder() {
  if (keep_) return;
  std::error_code ec;
  if (created_) {
    fs::remove_all(dir_, ec);
  } else {  // it was empty before
    for (const auto& e : fs::directory_iterator(dir_, ec)) fs::remove_all(e.path(), ec);
  }
}

Plugins load_plugins(const Mission& m, const RunOptions& o, EventHandler* platform_events) {
  const std::vector<fs::path> dirs = m.plugin_dirs.empty() ? std::vector<fs::path>{default_plugin_dir()} : m.plugin_dirs;
  Plugins p;
  p.platform_library = PluginLibrary::load(find_plugin(m.platform.name, dirs), SAR_PLUGIN_PLATFORM);
  p.detector_library = PluginLibrary::load(find_plugin(m.detector.name, dirs), SAR_PLUGIN_DETECTOR);
  nlohmann::json config = m.platform.config;
  if (m.file.has_parent_path()) config["base_dir"] = m.file.parent_path().string();
  config["origin"] = origin_json(m.origin);
  if (o.seed) config["seed"] = *o.seed;
  p.platform = std::make_unique<PlatformInstance>(p.platform_library, config.dump(), platform_events);
  p.flies_routes = p.platform->flies_routes();
  if (!p.flies_routes && o.seed)
    throw InputError("--seed: the platform '" + m.platform.name + "' replays recordings and draws nothing at random");
  return p;
}

// The colour check's Haar cascades and HOG need a body about this long in the colour image. The
// paper's rule is 30 px (PAL, 50 deg, at most ~50 m); measured on the defaults over
// data/missions/covers.json with PAL cameras from 25 to 80 m: 10 of 10 bodies at 33 px, 9 at 30 and
// 27, 6 at 25, 1 at 19 (the thermal stage found them all). The fall is below 27 px; 28 keeps a
// pixel of margin over those ten bodies.
constexpr double kLeastConfirmedBody_px = 28.0;

std::vector<std::string> resolution_warnings(const Mission& m, const Plugins& plugins) {
  std::vector<std::string> warnings;
  // The project's detector's colour check; another detector plugin says what it needs itself.
  if (!plugins.flies_routes || m.detector.name != "body_detector") return warnings;
  // The body the mission looks for (detection.body_length_m, the detector's own keys on top).
  const double body_m = detection_number(m, "body_length_m", db::FrameInset::kDefaultBodyLength_m);
  constexpr double kLowestAltitude_m = 2.0;  // planning's least altitude_m
  for (const MissionVehicle& v : m.vehicles) {
    const geo::Camera colour = geo::Camera::load_yaml(v.colour_camera);
    // Along the optical axis from the scan height (a nadir view, or the PTU's tilt below the
    // horizon), a body lying across the line of sight.
    const double depression_rad = std::clamp(-v.ptu.tilt_rad, 1e-3, M_PI / 2);
    const double range_m = v.spec.altitude_m / std::sin(depression_rad);
    const double focal_px = std::min(colour.intrinsics().fx_px, colour.intrinsics().fy_px);
    const double body_px = body_m * focal_px / range_m;
    if (body_px >= kLeastConfirmedBody_px) continue;
    const double highest_m = body_m * focal_px * std::sin(depression_rad) / kLeastConfirmedBody_px;
    const std::string remedy = highest_m >= kLowestAltitude_m
                                   ? "fly at most " + geo::format_number(std::floor(highest_m)) +
                                         " m (altitude_m) or give it a longer lens"
                                   : "point the camera further down (ptu.tilt_deg) or give it a longer lens";
    warnings.push_back("vehicle " + v.spec.id + ": at " + geo::format_number(v.spec.altitude_m) +
                       " m its colour camera shows a " + geo::format_number(body_m) + " m body " +
                       geo::format_number(std::floor(body_px * 10) / 10) +
                       " px long, and the colour check confirms bodies from about " +
                       geo::format_number(kLeastConfirmedBody_px) + " px: expect bodies missed; " + remedy);
  }
  return warnings;
}

// Vehicles flying routes from homes this close take off, climb and land at one spot at one moment
// (the executive starts them together and keeps no gap between them).
constexpr double kOwnHomeSpacing_m = 10.0;

std::vector<std::string> shared_home_warnings(const Mission& m, const Plugins& plugins) {
  std::vector<std::string> warnings;
  if (!plugins.flies_routes) return warnings;
  const geo::LocalFrame frame(m.origin);
  for (std::size_t i = 0; i < m.vehicles.size(); ++i)
    for (std::size_t j = i + 1; j < m.vehicles.size(); ++j) {
      const Eigen::Vector3d a = frame.to_ned(m.vehicles[i].spec.home),
                            b = frame.to_ned(m.vehicles[j].spec.home);
      const double apart_m = (a - b).head<2>().norm();
      if (apart_m >= kOwnHomeSpacing_m) continue;
      warnings.push_back("vehicles " + m.vehicles[i].spec.id + " and " + m.vehicles[j].spec.id + ": homes " +
                         geo::format_number(std::round(apart_m * 10) / 10) +
                         " m apart: they take off, climb and land there at the same moment; give each a home "
                         "at least " +
                         geo::format_number(kOwnHomeSpacing_m) + " m from the others");
    }
  return warnings;
}

void warn_before_flight(const Mission& m, const Plugins& plugins, MissionLog& log, const std::string& who,
                        bool quiet, std::vector<std::string>& notes) {
  std::vector<std::string> warnings = resolution_warnings(m, plugins);
  for (std::string& w : shared_home_warnings(m, plugins)) warnings.push_back(std::move(w));
  for (const std::string& w : warnings) {
    log.line(0, who, "warning: " + w);
    if (quiet) std::cerr << "warning: " << w << "\n";
    notes.push_back(w);
  }
}

std::optional<planning::ScanPlan> plan(const Mission& m, const Plugins& plugins, const fs::path& out) {
  if (!plugins.flies_routes) return std::nullopt;
  if (m.area.empty()) throw InputError(m.file.string() + ": mission.search_area: needed to plan a scan");
  planning::ScanProblem problem(geo::LocalFrame(m.origin), geo::Camera::load_yaml(m.vehicles.front().thermal_camera));
  problem.area = m.area;
  problem.no_fly = m.no_fly;
  problem.ptu = m.vehicles.front().ptu;
  for (const auto& v : m.vehicles) problem.vehicles.push_back(v.spec);
  planning::ScanPlan p = planning::plan_scan(problem, m.scan);
  planning::evaluate_coverage(p, problem, m.scan);
  planning::write_scan_files(out, p, problem);
  return p;
}

void refuse_homes_off_terrain(const Mission& m, const Plugins& plugins, const geo::LocalFrame& frame,
                              const geo::TerrainGrid* terrain) {
  // A DEM in feet or of another datum puts the ground far from where the helicopters stand: every
  // frame would be dropped as looking from below it, and the mission would report nothing found.
  // (A replayed recording flew where it flew: its frames under the ground are dropped one by one.)
  constexpr double kHomeOffTerrain_m = 30.0;
  for (std::size_t i = 0; terrain && plugins.flies_routes && i < m.vehicles.size(); ++i) {
    const Eigen::Vector3d home = frame.to_ned(m.vehicles[i].spec.home);
    const double ground_up_m = terrain->height_up_m(home.x(), home.y());
    const double above_m = -home.z() - ground_up_m;
    if (std::isfinite(ground_up_m) && std::abs(above_m) > kHomeOffTerrain_m)
      throw InputError(
          "mission.vehicles[" + std::to_string(i) + "].home: " + geo::format_number(std::abs(above_m)) +
          (above_m < 0 ? " m below" : " m above") + " the ground of terrain.file " +
          m.terrain->file.string() + " there (more than " + geo::format_number(kHomeOffTerrain_m) +
          " m off it: a DEM in feet, or of another vertical datum?)");
  }
}

std::vector<std::unique_ptr<VehicleRun>> add_vehicles(const Mission& m, const std::optional<planning::ScanPlan>& plan,
                                                      Plugins& plugins, const fs::path& out, const RunOptions& o,
                                                      MissionLog& log, const geo::LocalFrame& frame,
                                                      const geo::TerrainGrid* terrain) {
  const nlohmann::json truth = [&] {
    const auto t = plugins.platform->truth();
    return t ? truth_geojson(*t) : nlohmann::json();
  }();
  refuse_homes_off_terrain(m, plugins, frame, terrain);
  std::vector<std::unique_ptr<VehicleRun>> runs;
  for (std::size_t i = 0; i < m.vehicles.size(); ++i) {
    const MissionVehicle& mv = m.vehicles[i];
    // The plan left this vehicle no part of the area (the others cover it sooner): it stays home.
    if (plan && plan->vehicles[i].route.segments.empty()) {
      log.line(0, mv.spec.id, "no scan lines (the vehicles nearer the area fly them): stays on the ground");
      continue;
    }
    const bool flies = o.only_vehicle.empty() || o.only_vehicle == mv.spec.id;
    auto run = std::make_unique<VehicleRun>();
    run->id = mv.spec.id;
    run->log = &log;
    run->frame = &frame;
    run->flies_route = plugins.flies_routes;
    const Eigen::Vector3d home = frame.to_ned(mv.spec.home);
    nlohmann::json dc = m.detection;
    for (const auto& [k, v] : m.detector.config.items()) dc[k] = v;  // the plugin's own keys
    dc["vehicle_id"] = mv.spec.id;
    dc["mission"] = m.name;
    dc["database"] = (out / onboard_map_name(mv.spec.id)).string();
    dc["origin"] = origin_json(m.origin);
    dc["ground_down_m"] = home.z();
    if (m.terrain)
      dc["terrain"] = {{"file", m.terrain->file.string()},
                       {"altitude_datum", m.terrain->datum.kind == geo::VerticalDatum::Kind::ellipsoid ? "ellipsoid" : "orthometric"},
                       {"geoid_offset_m", m.terrain->datum.geoid_offset_m}};
    dc["thermal_camera"] = mv.thermal_camera.string();
    dc["colour_camera"] = mv.colour_camera.string();
    dc["colour_offset_m"] = {mv.colour_offset_m.x(), mv.colour_offset_m.y(), mv.colour_offset_m.z()};
    dc["excluded_regions"] = {(out / "excluded.geojson").string()};
    dc["saliency"] = m.saliency;
    if (flies) run->detector = std::make_unique<DetectorInstance>(plugins.detector_library, dc.dump(), run.get());
    run->coverage.thermal = geo::Camera::load_yaml(mv.thermal_camera);
    run->coverage.ground_down_m = home.z();
    run->coverage.terrain = terrain;

    std::vector<sar_waypoint> route;
    sar_platform_vehicle pv{};
    if (plan) {
      const planning::VehicleScan& vs = plan->vehicles[i];
      run->scan_start = vs.scan_start;
      run->scan_end = vs.scan_end;
      run->route_points = vs.route.points.size();
      for (std::size_t k = 0; k < vs.route.points.size(); ++k)
        route.push_back({vs.route.points[k].y(), vs.route.points[k].x(), home.z() - mv.spec.altitude_m,
                         k == 0 ? vs.route.segments.front().speed_mps : vs.route.segments[k - 1].speed_mps, 0.0});
      pv.record_after_index = static_cast<int32_t>(vs.scan_start);
      pv.record_until_index = static_cast<int32_t>(vs.scan_end);
    } else {
      // A replayed track: the route is only where the vehicle took off.
      route.push_back({home.x(), home.y(), home.z(), mv.spec.max_speed_mps, 0.0});
      route.push_back(route.front());
    }
    pv.id = run->id.c_str();
    pv.home_north_m = home.x();
    pv.home_east_m = home.y();
    pv.home_down_m = home.z();
    pv.route = route.data();
    pv.route_size = route.size();
    const std::string thermal = mv.thermal_camera.string(), colour = mv.colour_camera.string();
    pv.thermal_camera_yaml = thermal.c_str();
    pv.colour_camera_yaml = colour.c_str();
    for (int k = 0; k < 3; ++k) pv.colour_offset_m[k] = mv.colour_offset_m[k];
    pv.max_speed_mps = mv.spec.max_speed_mps;
    pv.max_accel_mps2 = mv.spec.max_accel_mps2;
    pv.max_yaw_rate_dps = mv.spec.max_yaw_rate_dps;
    pv.climb_rate_mps = mv.spec.climb_rate_mps;
    pv.frame_rate_hz = mv.frame_rate_hz;
    run->platform_index = plugins.platform->add_vehicle(pv);
    run->frames_expected = plugins.platform->frames_expected(run->platform_index);
    if (!o.record.empty()) {
      RecordPlan r;
      r.dir = fs::absolute(o.record) / mv.spec.id;
      r.header.vehicle_id = mv.spec.id;
      r.header.thermal_calibration = mv.thermal_camera;
      r.header.colour_calibration = mv.colour_camera;
      r.header.colour_offset_m = mv.colour_offset_m;
      r.header.origin = m.origin;
      // The flat ground the detector assumes, as a height at the origin: replayed, it is the
      // same plane to the last digit.
      r.header.ground_alt_m = m.origin.alt_m - home.z();
      r.header.mission = {{"name", m.name},
                          {"search_area", m.area_geojson},
                          {"excluded_regions", m.excluded_geojson},
                          {"detection", m.detection},
                          {"detector", m.detector.config},
                          {"saliency", m.saliency}};
      r.header.truth = truth;
      run->record = r;
    }
    if (flies) runs.push_back(std::move(run));
  }
  return runs;
}

double fly(std::vector<std::unique_ptr<VehicleRun>>& runs, PlatformInstance& platform, const RunOptions& o) {
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  long expected = 0;
  for (const auto& r : runs) expected = r->frames_expected < 0 || expected < 0 ? -1 : expected + r->frames_expected;
  const auto fly0 = Clock::now();
  std::atomic<bool> done{false};
  std::thread progress([&] {
    if (o.quiet) return;
    auto last_plain = Clock::now();
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      double t = 0;
      long frames = 0, seen = 0, confirmed = 0;
      for (const auto& r : runs) {
        t = std::max(t, r->sim_t_s.load());
        frames += r->frames_processed;
        seen += r->frames_processed + r->frames_dropped;
        confirmed += r->confirmed;
      }
      std::string phases;
      for (const auto& r : runs) phases += " " + r->id + ":" + to_string(r->phase.load());
      if (tty && expected > 0) {
        const double share = std::min(1.0, static_cast<double>(seen) / static_cast<double>(expected));
        const int filled = static_cast<int>(share * 30);
        std::fprintf(stderr, "\r\033[K [%s%s] %3.0f%% %ld/%ld frames | %ld bodies confirmed", std::string(filled, '#').c_str(),
                     std::string(30 - filled, '.').c_str(), 100 * share, seen, expected, confirmed);
      } else if (tty) {
        std::fprintf(stderr, "\r\033[K sim %6.1f s | %7ld frames | %3ld bodies confirmed |%s", t, frames, confirmed,
                     phases.c_str());
      } else if (Clock::now() - last_plain > std::chrono::seconds(10)) {
        last_plain = Clock::now();
        std::fprintf(stderr, "sim %.1f s, %ld frames, %ld bodies confirmed;%s\n", t, frames, confirmed, phases.c_str());
      }
    }
    if (tty) std::fprintf(stderr, "\r\033[K");
  });
  std::vector<std::thread> threads;
  for (auto& r : runs) threads.emplace_back([&, rp = r.get()] { rp->fly(platform, o.realtime); });
  for (auto& t : threads) t.join();
  done = true;
  progress.join();
  return std::chrono::duration<double>(Clock::now() - fly0).count();
}

std::vector<fs::path> close_maps(std::vector<std::unique_ptr<VehicleRun>>& runs, const fs::path& out, MissionLog& log) {
  std::vector<fs::path> maps;
  for (auto& r : runs) {
    const CallStatus s = r->detector->finish();
    if (!s.ok()) log.line(r->sim_t_s, r->id, "detector finish failed: " + s.message);
    r->detector.reset();
    const fs::path map = out / onboard_map_name(r->id);
    if (fs::exists(map)) {
      maps.push_back(map);
    } else {
      log.line(r->sim_t_s, r->id, "no onboard map (" + map.filename().string() + ") from the detector: nothing to merge");
    }
  }
  return maps;
}

void merge(const std::vector<fs::path>& maps, const Mission& m, const fs::path& out) {
  if (maps.empty()) {
    (void)db::Database::open(out / "merged.sqlite", m.origin);  // an empty map, so every output exists
  } else {
    db::merge_maps(maps, out / "merged.sqlite", m.saliency_rule);
  }
  const db::Database merged = db::Database::open_existing(out / "merged.sqlite", {.read_only = true});
  const auto bodies = merged.locations(db::LocationStatus::confirmed);
  db::write_text(out / "bodies.geojson", db::to_geojson(bodies, merged.frame()));
  db::write_text(out / "bodies.kml", db::to_kml(bodies, merged.frame()));
  db::write_text(out / "bodies.csv", db::to_csv(bodies));
}

// bodies.gpx: the confirmed bodies as waypoints and the planned routes as tracks, for a handheld GPS.
void write_gpx(const fs::path& out) {
  const db::Database merged = db::Database::open_existing(out / "merged.sqlite", {.read_only = true});
  std::vector<db::Track> tracks;
  for (const auto& [file, label] : {std::pair{"scan-routes.geojson", "scan"}, std::pair{"delivery-routes.geojson", "delivery"}})
    if (fs::exists(out / file))
      for (auto& t : db::tracks_of(geo::parse_json(geo::read_text_file(out / file), (out / file).string()), label))
        tracks.push_back(std::move(t));
  db::write_text(out / "bodies.gpx", db::to_gpx(merged.locations(db::LocationStatus::confirmed), tracks));
}

// --cot: a UDP socket to the TAK device, or none.
std::unique_ptr<CotSender> cot_sender(const RunOptions& o, const Mission& m) {
  if (o.cot.empty()) return nullptr;
  const double start_utc_s = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return std::make_unique<CotSender>(o.cot, "--cot", start_utc_s, m.saliency_rule.revisit_merge_radius_m);
}

// Each vehicle's confirmations sent on as they happen, with the map's ellipse when the onboard
// map already holds the body (the detector may not have committed it yet).
void send_confirmations(CotSender& sender, const Mission& m, const fs::path& out,
                        std::vector<std::unique_ptr<VehicleRun>>& runs) {
  for (auto& r : runs) {
    // Onboard ids are each vehicle's own: the vehicle is part of the event's uid.
    r->on_confirmed = [s = &sender, map = out / onboard_map_name(r->id), run = r.get(),
                       uid = "sar-" + m.name + "-" + r->id](const sar_event& e) {
      db::Location body;
      body.id = e.location_id;
      body.north_m = e.north_m;
      body.east_m = e.east_m;
      body.lat_deg = e.lat_deg;
      body.lon_deg = e.lon_deg;
      body.t_frame_s = e.t_frame_s;
      body.t_body_s = e.p_body * e.t_frame_s;
      try {
        const db::Database onboard = db::Database::open_existing(map, {.read_only = true});
        if (const auto stored = onboard.nearest_location(e.north_m, e.east_m, 0.5); stored && stored->id == e.location_id)
          body = *stored;
      } catch (const std::exception& ex) {
        run->log->line(e.t_s, run->id, std::string("cot: the onboard map could not be read, sent without its ellipse: ") + ex.what());
      }
      if (const std::string error = s->send(body, uid, e.t_s); !error.empty())
        run->log->line(e.t_s, run->id, "cot: body " + std::to_string(e.location_id) + " not sent: " + error, true);
    };
  }
}

nlohmann::json deliver(const Mission& m, const fs::path& out, MissionLog& log, double end_s) {
  if (!m.delivery) return nullptr;
  const geo::LocalFrame frame(m.origin);
  planning::DeliveryProblem dp;
  dp.frame = frame;
  const Eigen::Vector3d base = frame.to_ned(m.delivery->base);
  dp.base = {base.y(), base.x()};
  dp.bodies = bodies_from_map((out / "merged.sqlite").string(), frame);
  dp.no_fly = m.no_fly;
  dp.vehicles = m.delivery->vehicles;
  try {
    const planning::DeliveryPlan del = planning::plan_delivery(dp);
    planning::write_delivery_files(out, del, dp);
    return planning::to_json(del, dp);
  } catch (const InputError& e) {
    log.line(end_s, "executive", std::string("delivery not planned: ") + e.what());
    return {{"error", e.what()}};
  }
}

nlohmann::json evaluate(Plugins& plugins, const fs::path& out, const RunOptions& o) {
  // A truth of no body is evaluated too: every confirmed location there is a false positive.
  const auto truth = plugins.platform->truth();
  if (truth) write_json(out / "truth.geojson", truth_geojson(*truth));
  if (truth && o.evaluate_truth) return o.evaluate_truth(out);  // it draws the map with the truth
  const db::Database merged = db::Database::open_existing(out / "merged.sqlite", {.read_only = true});
  report::draw_map(out, merged, report::confirmed_only(merged));
  return nlohmann::json::object();
}

fs::path resolve_basemap(const Mission& m, const RunOptions& o) {
  if (o.basemap.empty()) return m.basemap;
  const fs::path basemap = fs::absolute(o.basemap);
  try {
    report::check_basemap(basemap);
  } catch (const InputError& e) {
    throw InputError(std::string("--basemap ") + e.what());
  }
  return basemap;
}

void write_mission_files(const Mission& m, const fs::path& out, const geo::LocalFrame& frame, const fs::path& basemap) {
  write_json(out / "search-area.geojson", m.area_geojson.is_null() ? nlohmann::json({{"type", "FeatureCollection"},
                                                                                      {"features", nlohmann::json::array()}})
                                                                   : m.area_geojson);
  write_json(out / "excluded.geojson", m.excluded_geojson);
  write_area_kml(out / "search-area.kml", m, frame);
  nlohmann::json map_inputs = {{"title", "sar mission '" + m.name + "': confirmed bodies"}};
  if (!basemap.empty()) map_inputs["basemap"] = basemap.string();
  write_json(out / "map.json", map_inputs);
}

int finish_run(const Mission& m, const RunOptions& o, const fs::path& out, Plugins& plugins,
               const std::optional<planning::ScanPlan>& scan, std::vector<std::unique_ptr<VehicleRun>>& runs,
               MissionLog& log, const nlohmann::json& platform_notes, const RunClock& clock,
               const nlohmann::json& report_extra) {
  const geo::LocalFrame frame(m.origin);
  const auto wall0 = clock.wall0;
  const auto fly0 = clock.fly0;
  const double fly_wall_s = clock.fly_wall_s;
  double landed_s = 0;  // the delivery is planned once every vehicle is down
  for (const auto& r : runs) landed_s = std::max(landed_s, r->sim_t_s.load());
  const nlohmann::json delivery = deliver(m, out, log, landed_s);
  write_gpx(out);
  const Covered covered = covered_ground(runs);
  write_json(out / "track.geojson", track_geojson(runs, covered, frame));
  const nlohmann::json evaluation = evaluate(plugins, out, o);

  // The report.
  nlohmann::json report = {{"command", o.command}, {"mission", m.name}, {"mission_file", m.file.string()}};
  for (const auto& [k, v] : evaluation.items()) report[k] = v;
  long processed = 0, dropped = 0, recorded = 0, candidates = 0, thermal_only = 0;
  double sim_time = 0, detector_ms = 0, thermal_ms = 0, classification_ms = 0, map_ms = 0;
  nlohmann::json vehicles = nlohmann::json::array(), notes = platform_notes;
  for (const auto& r : runs) {
    processed += r->frames_processed;
    dropped += r->frames_dropped;
    recorded += r->frames_recorded;
    candidates += r->candidates;
    thermal_only += r->thermal_only_frames;
    sim_time = std::max(sim_time, r->sim_t_s.load());
    detector_ms += r->detector_ms;
    thermal_ms += r->thermal_ms;
    classification_ms += r->classification_ms;
    map_ms += r->map_ms;
    for (const auto& n : r->notes) notes.push_back(n);
    vehicles.push_back({{"id", r->id},
                        {"frames_recorded", r->frames_recorded.load()},
                        {"frames_processed", r->frames_processed.load()},
                        {"frames_dropped", r->frames_dropped.load()},
                        {"frames_thermal_only", r->thermal_only_frames},
                        {"drop_reasons", r->drop_reasons},
                        {"drop_examples", r->drop_examples},
                        {"detector", r->detector_failed ? "failed" : "ok"},
                        {"detector_failure", r->detector_failure},
                        {"platform", r->platform_failure.empty() ? "ok" : "failed"},
                        {"platform_failure", r->platform_failure},
                        {"bodies_confirmed_onboard", r->confirmed.load()},
                        {"candidates", r->candidates},
                        {"candidates_classified_body", r->classified_body},
                        {"candidates_excluded", r->dropped_excluded},
                        {"flight_s", r->sim_t_s.load()},
                        {"wall_s", r->wall_s},
                        {"frames_in_recording", r->frames_written}});
  }
  const auto per_frame = [&](double ms) { return processed ? ms / static_cast<double>(processed) : 0.0; };
  const db::Database merged = db::Database::open_existing(out / "merged.sqlite", {.read_only = true});
  const auto confirmed = merged.locations(db::LocationStatus::confirmed);
  int thermal_only_bodies = 0;
  for (const auto& l : confirmed) thermal_only_bodies += l.colour_checked ? 0 : 1;
  report["frames_processed"] = processed;
  report["frames_dropped"] = dropped;
  report["frames_recorded"] = recorded;
  report["frames_thermal_only"] = thermal_only;
  report["candidates"] = candidates;
  report["bodies_confirmed"] = confirmed.size();
  report["bodies_thermal_only"] = thermal_only_bodies;
  report["covered_km2"] = covered.area_m2 / 1e6;
  report["confirmed_per_km2"] = covered.area_m2 > 0 ? static_cast<double>(confirmed.size()) / (covered.area_m2 / 1e6) : 0.0;
  report["processing_hz"] = fly_wall_s > 0 ? static_cast<double>(processed) / fly_wall_s : 0.0;
  report["detector_ms_per_frame"] = per_frame(detector_ms);
  report["stage_ms_per_frame"] = {{"thermal", per_frame(thermal_ms)},
                                  {"classification", per_frame(classification_ms)},
                                  {"map", per_frame(map_ms)},
                                  {"detector_total", per_frame(detector_ms)}};
  report["sim_time_s"] = sim_time;
  report["vehicles"] = vehicles;
  report["notes"] = notes;
  report["scan"] = scan ? planning::to_json(*scan) : nlohmann::json();
  report["delivery"] = delivery;
  report["terrain"] = m.terrain ? nlohmann::json(m.terrain->file.string()) : nlohmann::json("flat ground at each vehicle's home");
  report["recording"] = o.record.empty() ? nlohmann::json() : nlohmann::json(fs::absolute(o.record).string());
  report["realtime"] = o.realtime;
  report["wall_s"] = std::chrono::duration<double>(Clock::now() - wall0).count();
  report["wall_setup_s"] = std::chrono::duration<double>(fly0 - wall0).count();  // plan, plugins, world
  report["wall_flight_s"] = fly_wall_s;
  for (const auto& [k, v] : report_extra.items()) report[k] = v;
  write_json(out / "report.json", report);
  log.line(sim_time, "executive", "mission complete: report.json written");
  log.put_in_time_order();

  if (o.json) {
    std::cout << report.dump(2) << "\n";
  } else if (!o.quiet) {
    print_summary(report, vehicles, out, o, runs.size());
  }
  // A detector that refused every frame it was given searched nothing: its settings do not fit the
  // frames (an encoding the platform does not send), which "0 found, detector ok" would hide.
  long refused = 0;
  std::string refusal;
  for (const auto& r : runs) {
    refused += r->frames_refused;
    if (refusal.empty() && r->drop_examples.count("detector")) refusal = r->drop_examples.at("detector");
  }
  if (processed == 0 && refused > 0)
    throw InputError("the detector refused all " + std::to_string(refused) +
                     " frames it was given (first: " + refusal.substr(0, 200) +
                     "): do the mission's detection settings (detection.encoding) fit " +
                     "the platform's frames? Outputs and mission.log in " + out.string());
  return 0;
}

int run_mission(const Mission& m, const RunOptions& o) {
  OutputFolder folder(o.out);
  return run_mission(m, o, folder);
}

int run_mission(const Mission& m, const RunOptions& o, OutputFolder& folder) {
  const auto wall0 = Clock::now();
  // Frame-sized buffers come and go every frame: keep them on the heap instead of fresh mmaps,
  // whose page faults cost 10-15 % of a mission on this virtual machine (perf).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const fs::path& out = folder.dir();
  if (!o.record.empty()) {
    const fs::path rec = fs::absolute(o.record);
    std::error_code ec;
    if (fs::exists(rec, ec) && !(fs::is_directory(rec, ec) && fs::is_empty(rec, ec)))
      throw InputError("--record " + rec.string() + ": exists and is not an empty directory");
    if (rec == out) throw InputError("--record: the recording needs its own folder, not the output folder");
  }
  const geo::LocalFrame frame(m.origin);
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  MissionLog log(out / "mission.log", o.quiet, tty);
  VehicleRun platform_events;  // the platform's own events
  platform_events.id = "platform";
  platform_events.log = &log;

  // What goes out after landing or during the flight is checked first: a mistake there must not
  // cost the planning, let alone the flight.
  const fs::path basemap = resolve_basemap(m, o);
  std::unique_ptr<CotSender> cot = cot_sender(o, m);

  Plugins plugins = load_plugins(m, o, &platform_events);
  const std::optional<planning::ScanPlan> scan = plan(m, plugins, out);
  warn_before_flight(m, plugins, log, "executive", o.quiet, platform_events.notes);
  const std::optional<geo::TerrainGrid> terrain =
      m.terrain ? std::optional<geo::TerrainGrid>(geo::load_dem(m.terrain->file, frame, m.terrain->datum, m.terrain->spacing_m))
                : std::nullopt;
  write_mission_files(m, out, frame, basemap);
  if (scan) {
    log.line(0, "executive", "mission '" + m.name + "': " + std::to_string(m.vehicles.size()) + " vehicles, scan planned (" +
                                 std::to_string(static_cast<int>(scan->metrics.max_flight_time_s)) + " s longest flight)");
  } else {
    log.line(0, "executive", "mission '" + m.name + "': " + std::to_string(m.vehicles.size()) +
                                 " recorded flights replayed (the recorded track is what was flown)");
  }
  auto runs = add_vehicles(m, scan, plugins, out, o, log, frame, terrain ? &*terrain : nullptr);
  if (cot) send_confirmations(*cot, m, out, runs);
  folder.keep();  // from here on, the outputs are the run's record

  const auto fly0 = Clock::now();
  const double fly_wall_s = fly(runs, *plugins.platform, o);
  merge(close_maps(runs, out, log), m, out);
  return finish_run(m, o, out, plugins, scan, runs, log, platform_events.notes, {wall0, fly0, fly_wall_s});
}

void add_output_options(CLI::App* cmd, RunOptions& o) {
  const auto non_empty = [](const std::string& s) { return s.empty() ? std::string("must not be empty") : std::string(); };
  cmd->add_option("--cot", o.cot,
                  "send each body as it is confirmed to a TAK device, as a Cursor on Target event (udp://HOST:PORT)")
      ->check(non_empty);
  cmd->add_option("--basemap", o.basemap, "an orthophoto GeoTIFF drawn under map.png and map.svg (over the mission's basemap)")
      ->check(non_empty);
}

}  // namespace sar::executive
