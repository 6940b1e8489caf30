// `sar plan scan | delivery`: the planners on operator files, writing QGroundControl plans and
// route GeoJSON/KML, printing the metrics.
#include "delivery_bodies.hpp"

#include <sar/db/database.hpp>
#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/polygon_file.hpp>
#include <sar/planning/plan_files.hpp>

#include <cstdio>
#include <iostream>
#include <map>
#include <memory>

namespace sar::executive {

namespace {

struct PathOptions {
  std::string planner = "prm_star";
  double clearance_m = 0.0;
  unsigned seed = 1;

  planning::PathPlannerConfig config() const {
    planning::PathPlannerConfig c;
    c.algorithm = planning::path_algorithm_from_string(planner);
    if (!(clearance_m >= 0.0)) throw InputError("--clearance-m must be at least 0");
    c.clearance_m = clearance_m;
    c.seed = seed;
    return c;
  }
  void add(CLI::App* cmd) {
    cmd->add_option("--planner", planner, "OMPL planner for blocked legs: prm_star, rrt_star, bit_star");
    cmd->add_option("--clearance-m", clearance_m, "extra distance kept from no-fly zones, metres")
        ->check(CLI::Range(0.0, 10'000.0));
    cmd->add_option("--seed", seed, "planner seed (PRM* plans repeat exactly for one seed)");
  }
};

// No-fly zones: every polygon of the file but a plan's survey polygons and inclusion zones.
std::vector<geo::PolygonFeature> read_no_fly(const std::string& file, const geo::LocalFrame& frame) {
  std::vector<geo::PolygonFeature> zones = geo::read_polygon_features(file, frame);
  std::erase_if(zones, [](const geo::PolygonFeature& f) { return !geo::is_exclusion(f); });
  return zones;
}

geo::MultiPolygon union_of(const std::vector<geo::PolygonFeature>& zones) {
  std::vector<geo::Polygon> all;
  for (const auto& f : zones) all.insert(all.end(), f.shape.begin(), f.shape.end());
  return geo::union_all(all);
}

// A place to take off from inside a zone is refused naming the zone (the planners see only their
// union, and an operator with a dozen zones drawn needs to know which one to move).
void refuse_inside(const std::vector<geo::PolygonFeature>& zones, const geo::PointEN& place,
                   const std::string& what) {
  if (const geo::PolygonFeature* zone = geo::feature_holding(zones, place))
    throw InputError(what + " lies inside no-fly zone " + geo::describe(*zone));
}

struct ScanOptions {
  std::string area, nofly, vehicles, camera, out;
  double tilt_deg = -90.0, pan_deg = 0.0;
  planning::ScanConfig
      scan;  ///< side_overlap, observation_margin, lean_margin_deg, frame_inset_m, shortest_sweeps
  db::SaliencyRule rule;  ///< min_observation_s: the time in view the plan guarantees
  bool json = false;
  PathOptions paths;
};

int run_scan(const ScanOptions& o) {
  const std::vector<planning::VehicleSpec> vehicles = planning::read_vehicles(o.vehicles);
  const geo::LocalFrame frame(vehicles.front().home);  // ground height: the first home's
  planning::ScanProblem problem(frame, geo::Camera::load_yaml(o.camera));
  geo::SearchAreaPolygons area = geo::search_area_of(geo::read_polygon_features(o.area, frame), o.area);
  problem.area = std::move(area.area);
  // The area file's zones of kind no_fly (a plan's geofence exclusions) and --nofly's.
  std::vector<geo::PolygonFeature> zones;
  for (const auto& f : area.excluded)
    if (geo::kind_of(f) == geo::kNoFlyKind) zones.push_back(f);
  if (!o.nofly.empty())
    for (auto& f : read_no_fly(o.nofly, frame)) zones.push_back(std::move(f));
  problem.no_fly = union_of(zones);
  for (const auto& v : vehicles) {
    const Eigen::Vector3d home = frame.to_ned(v.home);
    refuse_inside(zones, {home.y(), home.x()}, o.vehicles + ": vehicle " + v.id + ": its home");
  }
  problem.vehicles = vehicles;
  problem.ptu = {geo::deg_to_rad(o.pan_deg), geo::deg_to_rad(o.tilt_deg)};
  planning::ScanConfig config = o.scan;
  if (!(config.side_overlap >= 0 && config.side_overlap <= 0.9))
    throw InputError("--overlap must be in [0, 0.9]");
  if (!(config.observation_margin >= 0 && config.observation_margin <= 5))
    throw InputError("--margin must be in [0, 5]");
  config.min_observation_s = o.rule.min_observation_s;
  config.paths = o.paths.config();
  planning::ScanPlan plan = planning::plan_scan(problem, config);
  planning::evaluate_coverage(plan, problem, config);
  planning::write_scan_files(o.out, plan, problem);
  const nlohmann::json metrics = planning::to_json(plan);
  if (o.json) {
    std::cout << metrics.dump(2) << "\n";
    return 0;
  }
  const auto& m = plan.metrics;
  std::printf("scan plan: %zu vehicles, sweep direction %.1f deg, planned in %.1f ms\n", plan.vehicles.size(),
              plan.sweep_direction_deg, m.plan_ms);
  std::printf("  coverage %.2f %%, least observation %.1f s (needed %.1f s)\n", 100 * m.coverage,
              m.min_observation_s, config.min_observation_s);
  std::printf(
      "  sweep %.0f m against a nominal %.0f m (area / line spacing; ratio %.3f), route %.0f m, longest "
      "flight %.0f s\n",
      m.sweep_length_m, m.nominal_sweep_m, m.sweep_ratio, m.route_length_m, m.max_flight_time_s);
  for (const auto& v : plan.vehicles)
    if (v.route.segments.empty())
      std::printf("  %-8s no lines (the vehicles nearer the area fly them): stays on the ground\n",
                  v.vehicle_id.c_str());
    else
      std::printf("  %-8s %2d lines in %d cells, %.1f m/s, route %.0f m, flight %.0f s -> %s\n",
                  v.vehicle_id.c_str(), v.lines, v.cells, v.sweep.scan_speed_mps, v.route.length_m(),
                  v.flight_time_s,
                  (std::filesystem::path(o.out) / ("scan-" + v.vehicle_id + ".plan")).c_str());
  return 0;
}

struct DeliveryOptions {
  std::string map, nofly, vehicles, out;
  std::vector<double> base;
  bool json = false;
  PathOptions paths;
};

// Point and MultiPoint features (our bodies.geojson, or any): properties p_body, id, status (only
// "confirmed" bodies are planned when a status is given), ellipse95_semi_major_m / _minor_m. Our
// error ellipses (role error_ellipse_95) are skipped; any other shape is refused, since a body
// dropped without a word is a body nobody flies to.
std::vector<planning::DeliveryBody> bodies_from_geojson(const std::string& file,
                                                        const geo::LocalFrame& frame) {
  const nlohmann::json doc = geo::parse_json(geo::read_text_file(file), file);
  if (!doc.is_object() || !doc.contains("features") || !doc["features"].is_array())
    throw InputError(file + ": expected a GeoJSON FeatureCollection");
  std::vector<planning::DeliveryBody> out;
  std::map<std::string, std::size_t> feature_of_id;  // trips name their bodies: one id, one body
  const auto& features = doc["features"];
  for (std::size_t i = 0; i < features.size(); ++i) {
    const std::string at = file + ": feature " + std::to_string(i);
    const auto& f = features[i];
    if (!f.is_object() || !f.contains("geometry") || !f["geometry"].is_object())
      throw InputError(at + ": no geometry");
    const auto props =
        f.contains("properties") && f["properties"].is_object() ? f["properties"] : nlohmann::json::object();
    if (props.value("role", nlohmann::json()) == "error_ellipse_95") continue;
    const auto& geometry = f["geometry"];
    const std::string type = geometry.contains("type") && geometry["type"].is_string()
                                 ? geometry["type"].get<std::string>()
                                 : std::string("(none)");
    if (type != "Point" && type != "MultiPoint")
      throw InputError(at + ": geometry type '" + shown_in_message(type) +
                       "' is not a body's position (Point or MultiPoint)");
    if (props.contains("status") && props["status"] != db::to_text(db::LocationStatus::confirmed)) continue;
    const auto& c = geometry.contains("coordinates") ? geometry["coordinates"] : nlohmann::json();
    if (type == "MultiPoint" && (!c.is_array() || c.empty()))
      throw InputError(at + ": a MultiPoint's coordinates are not a list of [lon, lat]");
    const nlohmann::json points = type == "Point" ? nlohmann::json::array({c}) : c;
    for (std::size_t k = 0; k < points.size(); ++k) {
      const auto& p = points[k];
      const std::string point_at = type == "Point" ? at : at + " point " + std::to_string(k);
      if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number())
        throw InputError(point_at + ": coordinates are not [lon, lat]");
      const geo::Geodetic g{p[1].get<double>(), p[0].get<double>(), frame.origin().alt_m};
      geo::validate_geodetic(g, point_at + " coordinates");
      planning::DeliveryBody b;
      b.id = props.contains("id")
                 ? (props["id"].is_string() ? props["id"].get<std::string>() : props["id"].dump())
                 : "body" + std::to_string(out.size() + 1);
      if (type == "MultiPoint" && props.contains("id")) b.id += "." + std::to_string(k + 1);
      if (const auto [it, fresh] = feature_of_id.emplace(b.id, i); !fresh)
        throw InputError(point_at + ": properties.id '" + b.id + "' is feature " +
                         std::to_string(it->second) + "'s too: the trips could not tell the bodies apart");
      if (props.contains("p_body")) {
        if (!props["p_body"].is_number() || props["p_body"].get<double>() < 0 ||
            props["p_body"].get<double>() > 1)
          throw InputError(at + ": properties.p_body must be a number in [0, 1]");
        b.p_body = props["p_body"].get<double>();
      }
      b.ellipse_major_m = props.value("ellipse95_semi_major_m", 0.0);
      b.ellipse_minor_m = props.value("ellipse95_semi_minor_m", 0.0);
      const Eigen::Vector3d ned = frame.to_ned(g);
      b.position = {ned.y(), ned.x()};
      out.push_back(b);
    }
  }
  return out;
}

int run_delivery(const DeliveryOptions& o) {
  if (o.base.size() != 2 && o.base.size() != 3) throw InputError("--base: expected LAT,LON or LAT,LON,ALT");
  const geo::Geodetic base{o.base[0], o.base[1], o.base.size() == 3 ? o.base[2] : 0.0};
  geo::validate_geodetic(base, "--base");
  planning::DeliveryProblem problem;
  problem.frame = geo::LocalFrame(base);
  problem.base = {0.0, 0.0};
  problem.vehicles = planning::read_vehicles(o.vehicles);
  const std::filesystem::path map(o.map);
  problem.bodies = map.extension() == ".geojson" || map.extension() == ".json"
                       ? bodies_from_geojson(o.map, problem.frame)
                       : bodies_from_map(o.map, problem.frame);
  if (!o.nofly.empty()) {
    const std::vector<geo::PolygonFeature> zones = read_no_fly(o.nofly, problem.frame);
    refuse_inside(zones, problem.base, "--base");
    problem.no_fly = union_of(zones);
  }
  planning::DeliveryConfig config;
  config.paths = o.paths.config();
  const planning::DeliveryPlan plan = planning::plan_delivery(problem, config);
  planning::write_delivery_files(o.out, plan, problem);
  if (o.json) {
    std::cout << planning::to_json(plan, problem).dump(2) << "\n";
    return 0;
  }
  const auto& m = plan.metrics;
  std::printf(
      "delivery plan: %d of %zu bodies served, all within %.0f s, %.0f m flown, planned in %.1f ms "
      "(%d legs, %d around no-fly zones)\n",
      m.served, problem.bodies.size(), m.makespan_s, m.total_length_m, m.plan_ms, m.legs, m.ompl_legs);
  for (const auto& v : plan.vehicles) {
    std::printf("  %-8s %zu trips, done at %.0f s\n", v.vehicle_id.c_str(), v.trips.size(), v.finish_s);
    for (std::size_t t = 0; t < v.trips.size(); ++t) {
      std::printf("    trip %zu:", t + 1);
      for (std::size_t k = 0; k < v.trips[t].bodies.size(); ++k)
        std::printf(" %s (p %.2f, %.0f s)", problem.bodies[v.trips[t].bodies[k]].id.c_str(),
                    problem.bodies[v.trips[t].bodies[k]].p_body, v.trips[t].served_s[k]);
      std::printf("\n");
    }
  }
  for (const auto& u : plan.unreachable)
    std::printf("  UNREACHABLE %s: %s\n", problem.bodies[u.body].id.c_str(), u.reason.c_str());
  return 0;
}

}  // namespace

std::vector<planning::DeliveryBody> bodies_from_map(const std::string& file, const geo::LocalFrame& frame) {
  const db::Database map = db::Database::open_existing(file, {.read_only = true});
  std::vector<planning::DeliveryBody> out;
  for (const auto& l : map.locations(db::LocationStatus::confirmed)) {
    const Eigen::Vector3d ned = frame.to_ned({l.lat_deg, l.lon_deg, frame.origin().alt_m});
    const db::ErrorEllipse e = l.error_ellipse_95();
    out.push_back(
        {"location" + std::to_string(l.id), {ned.y(), ned.x()}, l.p_body(), e.semi_major_m, e.semi_minor_m});
  }
  return out;
}


void add_plan_commands(CLI::App& app, Action& action) {
  CLI::App* plan = app.add_subcommand("plan", "Scan patterns before take-off, supply deliveries after");
  plan->require_subcommand(1);

  auto s = std::make_shared<ScanOptions>();
  CLI::App* scan = plan->add_subcommand("scan", "Coverage routes for the search area, one per vehicle");
  scan->add_option("--area", s->area, "search area: GeoJSON, KML or a QGroundControl .plan (docs/operator-files.md)")
      ->required();
  scan->add_option("--nofly", s->nofly, "no-fly zones: GeoJSON, KML or a .plan's exclusion geofence");
  scan->add_option("--vehicles", s->vehicles, "vehicles.json (docs/planning.md)")->required();
  scan->add_option("--camera", s->camera, "camera calibration, OpenCV YAML")->required();
  scan->add_option("--out", s->out, "output folder")->required();
  scan->add_option("--overlap", s->scan.side_overlap, "side overlap fraction");
  add_parameter_option(scan, db::saliency_rule_parameters(), "min_observation_s", "--min-observation-s", s->rule);
  scan->add_option("--margin", s->scan.observation_margin, "extra observation time planned for, fraction");
  scan->add_option("--lean-margin-deg", s->scan.lean_margin_deg,
                   "airframe lean the area's edges stay covered under (deg; the default about a 10 m/s wind)")
      ->check(finite_number() & CLI::Range(0.0, 30.0));
  scan->add_option("--frame-inset-m", s->scan.frame_inset_m,
                   "border of each thermal frame that earns no time in view (the body detector's: " +
                       geo::format_number(db::FrameInset::inset_m()) + " m)")
      ->check(finite_number() & CLI::Range(0.0, 50.0));
  // The mission file's ranges (docs/mission-format.md): a .plan carries the pan as the gimbal's yaw.
  scan->add_option("--ptu-tilt-deg", s->tilt_deg, "PTU tilt (-90 looks straight down)")
      ->check(finite_number() & CLI::Range(-90.0, 0.0));
  scan->add_option("--ptu-pan-deg", s->pan_deg, "PTU pan (positive to the right)")
      ->check(finite_number() & CLI::Range(-180.0, 180.0));
  scan->add_flag("--shortest-sweeps", s->scan.shortest_sweeps,
                 "per cell the shortest sweep length, not the fastest");
  scan->add_flag("--json", s->json, "print the metrics as JSON");
  s->paths.add(scan);
  scan->callback([&action, s] { action = [s] { return run_scan(*s); }; });

  auto d = std::make_shared<DeliveryOptions>();
  CLI::App* del = plan->add_subcommand("delivery", "Supply trips to the confirmed bodies");
  del->add_option("--map", d->map, "merged map (.sqlite) or bodies (.geojson)")->required();
  del->add_option("--base", d->base, "LAT,LON[,ALT] of the base")->delimiter(',')->required();
  del->add_option("--nofly", d->nofly, "no-fly zones: GeoJSON, KML or a .plan's exclusion geofence");
  del->add_option("--vehicles", d->vehicles, "vehicles.json (docs/planning.md)")->required();
  del->add_option("--out", d->out, "output folder")->required();
  del->add_flag("--json", d->json, "print the plan as JSON");
  d->paths.add(del);
  del->callback([&action, d] { action = [d] { return run_delivery(*d); }; });
}

}  // namespace sar::executive
