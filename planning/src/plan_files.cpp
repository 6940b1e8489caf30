// QGroundControl plans, route GeoJSON/KML and vehicles.json.
#include "sar/planning/plan_files.hpp"
#include <sar/geo/json_node.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "sar/geo/error.hpp"
#include "sar/geo/geojson.hpp"
#include "sar/geo/polygon_file.hpp"

namespace bg = boost::geometry;

namespace sar::planning {

// ---------------------------------------------------------------------------------------------
// vehicles.json

namespace {

double number(const nlohmann::json& v, const std::string& path) {
  if (!v.is_number()) throw InputError(path + ": expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InputError(path + ": not finite");
  return d;
}

}  // namespace

const std::vector<geo::Parameter<VehicleSpec>>& vehicle_parameters() {
  using V = VehicleSpec;
  // Lower bounds a helicopter can have: below them a plan never ends (1e-9 m/s) or its footprint
  // has no pixels (1e-9 m).
  static const std::vector<geo::Parameter<V>> table = {
      {"altitude_m", "m", 2, 500, "scan, transit and delivery height above home", &V::altitude_m},
      {"max_speed_mps", "m/s", 0.5, 50, "transit speed; the scan speed is at most this", &V::max_speed_mps},
      {"max_accel_mps2", "m/s2", 0.1, 10, "along the path", &V::max_accel_mps2},
      {"max_yaw_rate_dps", "deg/s", 1, 360, "turning on the spot at a stop", &V::max_yaw_rate_dps},
      {"climb_rate_mps", "m/s", 0.1, 20, "take-off and landing", &V::climb_rate_mps},
      {"packages_per_trip", "1", 1, 100, "delivery capacity", nullptr, &V::packages_per_trip},
      {"endurance_s", "s", 10, 36000, "longest trip, take-off to landing; a longer scan plan is refused",
       &V::endurance_s},
      {"drop_time_s", "s", 0, 600, "hover at a body while the package goes down", &V::drop_time_s},
      {"reload_time_s", "s", 0, 36000, "on the ground at the base between trips", &V::reload_time_s},
  };
  return table;
}

std::vector<VehicleSpec> parse_vehicles(const nlohmann::json& doc, const std::string& source) {
  if (!doc.is_object() || !doc.contains("vehicles") || !doc["vehicles"].is_array())
    throw InputError(source + ": expected an object with a 'vehicles' array");
  for (const auto& [key, _] : doc.items())
    if (key != "vehicles") throw InputError(source + ": " + key + ": unknown key");
  std::vector<VehicleSpec> out;
  std::set<std::string> ids;
  const auto& list = doc["vehicles"];
  if (list.empty()) throw InputError(source + ": vehicles: at least one vehicle is needed");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = source + ": vehicles[" + std::to_string(i) + "]";
    const auto& v = list[i];
    if (!v.is_object()) throw InputError(at + ": expected an object");
    VehicleSpec s;
    if (!v.contains("id") || !v["id"].is_string() || v["id"].get<std::string>().empty())
      throw InputError(at + ".id: expected a non-empty string");
    s.id = v["id"].get<std::string>();
    check_vehicle_id(s.id, at + ".id");
    if (!ids.insert(s.id).second) throw InputError(at + ".id: '" + s.id + "' is used twice");
    if (!v.contains("home") || !v["home"].is_object())
      throw InputError(at + ".home: expected {lat, lon, alt_m}");
    for (const auto& [key, _] : v["home"].items())
      if (key != "lat" && key != "lon" && key != "alt_m")
        throw InputError(at + ".home." + key + ": unknown key");
    for (const char* key : {"lat", "lon", "alt_m"})
      if (!v["home"].contains(key)) throw InputError(at + ".home." + key + ": missing");
    s.home = {number(v["home"]["lat"], at + ".home.lat"), number(v["home"]["lon"], at + ".home.lon"),
              number(v["home"]["alt_m"], at + ".home.alt_m")};
    geo::validate_geodetic(s.home, at + ".home");
    nlohmann::json limits = nlohmann::json::object();
    for (const auto& [key, value] : v.items()) {
      if (key == "id" || key == "home") continue;
      if (key == "payload") {
        if (!value.is_string() || (value != "winch" && value != "gripper"))
          throw InputError(at + ".payload: expected \"winch\" or \"gripper\"");
        s.payload = value.get<std::string>();
        continue;
      }
      limits[key] = value;
    }
    geo::apply_parameters(vehicle_parameters(), limits, at, s);
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<VehicleSpec> read_vehicles(const std::filesystem::path& file) {
  const std::string text = geo::read_text_file(file);
  return parse_vehicles(geo::parse_json(text, file.string()), file.string());
}

// ---------------------------------------------------------------------------------------------
// QGroundControl plans

namespace {

constexpr int kFrameMission = 2;      // MAV_FRAME_MISSION: no position
constexpr int kFrameRelativeAlt = 3;  // MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home

geo::Geodetic to_geodetic(const geo::LocalFrame& frame, const geo::PointEN& p,
                          double alt_above_origin_m = 0.0) {
  return frame.to_geodetic({p.y(), p.x(), -alt_above_origin_m});
}

class Mission {
 public:
  void nav(int command, const geo::Geodetic& g, double alt_rel_m, double param1 = 0.0) {
    add(command, kFrameRelativeAlt, {param1, 0.0, 0.0, NAN, g.lat_deg, g.lon_deg, alt_rel_m}, alt_rel_m);
  }
  void action(int command, std::array<double, 7> params) { add(command, kFrameMission, params, 0.0); }
  nlohmann::json items() const { return items_; }

 private:
  void add(int command, int frame, const std::array<double, 7>& params, double alt) {
    nlohmann::json p = nlohmann::json::array();
    for (double v : params) p.push_back(std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v));
    nlohmann::json item = {{"type", "SimpleItem"}, {"autoContinue", true},
                           {"command", command},   {"doJumpId", static_cast<int>(items_.size()) + 1},
                           {"frame", frame},       {"params", p}};
    if (frame == kFrameRelativeAlt) {
      item["Altitude"] = alt;
      item["AltitudeMode"] = 1;  // relative to home
      item["AMSLAltAboveTerrain"] = nullptr;
    }
    items_.push_back(std::move(item));
  }
  nlohmann::json items_ = nlohmann::json::array();
};

nlohmann::json plan_document(const Mission& mission, const geo::Geodetic& home, double cruise_mps,
                             double hover_mps, const geo::MultiPolygon& no_fly,
                             const geo::LocalFrame& frame) {
  return {{"fileType", "Plan"},
          {"version", 1},
          {"groundStation", "QGroundControl"},
          {"mission",
           {{"version", 2},
            {"firmwareType", 0},  // MAV_AUTOPILOT_GENERIC
            {"vehicleType", 4},   // MAV_TYPE_HELICOPTER
            {"cruiseSpeed", cruise_mps},
            {"hoverSpeed", hover_mps},
            {"plannedHomePosition", {home.lat_deg, home.lon_deg, home.alt_m}},
            {"items", mission.items()}}},
          {"geoFence", geo::qgc_geofence(no_fly, frame)},
          {"rallyPoints", {{"version", 2}, {"points", nlohmann::json::array()}}}};
}

// Waypoints of route points [from, to], with a speed change wherever the speed changes.
void waypoints(Mission& m, const Route& route, std::size_t from, std::size_t to, const geo::LocalFrame& frame,
               double alt, double& speed) {
  for (std::size_t i = from; i <= to && i < route.points.size(); ++i) {
    if (i > 0 && i - 1 < route.segments.size() && route.segments[i - 1].speed_mps != speed) {
      speed = route.segments[i - 1].speed_mps;
      m.action(mav_cmd::kChangeSpeed, {1, speed, -1, 0, 0, 0, 0});
    }
    if (i > 0) m.nav(mav_cmd::kWaypoint, to_geodetic(frame, route.points[i]), alt);
  }
}

}  // namespace

nlohmann::json scan_plan_file(const ScanPlan& plan, std::size_t vehicle, const ScanProblem& problem) {
  const VehicleScan& scan = plan.vehicles.at(vehicle);
  const VehicleSpec& spec = problem.vehicles.at(vehicle);
  const geo::LocalFrame& frame = problem.frame;
  Mission m;
  const double alt = spec.altitude_m;
  const geo::Geodetic home = spec.home;
  m.nav(mav_cmd::kTakeoff, home, alt);
  double speed = -1;
  if (!scan.route.empty()) {
    waypoints(m, scan.route, 1, scan.scan_start, frame, alt, speed);
    m.action(mav_cmd::kGimbalPitchYaw,
             {problem.ptu.tilt_rad * 180 / M_PI, problem.ptu.pan_rad * 180 / M_PI, NAN, NAN, 0, 0, 0});
    m.action(mav_cmd::kVideoStart, {0, 0, 0, 0, 0, 0, 0});
    waypoints(m, scan.route, scan.scan_start + 1, scan.scan_end, frame, alt, speed);
    m.action(mav_cmd::kVideoStop, {0, 0, 0, 0, 0, 0, 0});
    waypoints(m, scan.route, scan.scan_end + 1, scan.route.points.size() - 1, frame, alt, speed);
  }
  m.nav(mav_cmd::kLand, home, 0.0);
  return plan_document(m, home, spec.max_speed_mps, scan.sweep.scan_speed_mps, problem.no_fly, frame);
}

nlohmann::json delivery_plan_file(const DeliveryPlan& plan, std::size_t vehicle,
                                  const DeliveryProblem& problem) {
  const VehicleDelivery& d = plan.vehicles.at(vehicle);
  const VehicleSpec& spec = problem.vehicles.at(vehicle);
  const geo::LocalFrame& frame = problem.frame;
  const geo::Geodetic base = to_geodetic(frame, problem.base);
  const double alt = spec.altitude_m;
  Mission m;
  double speed = -1;
  for (const Trip& trip : d.trips) {
    // Between trips the vehicle lands for reloading; the crew resumes the mission from here.
    m.nav(mav_cmd::kTakeoff, base, alt);
    std::size_t from = 1;
    for (std::size_t drop : trip.drop_points) {
      waypoints(m, trip.route, from, drop - 1, frame, alt, speed);
      m.nav(mav_cmd::kWaypoint, to_geodetic(frame, trip.route.points[drop]), alt, spec.drop_time_s);
      if (spec.payload == "winch")
        m.action(mav_cmd::kWinch, {1, 1, alt, 1.0, 0, 0, 0});  // lower the package
      else
        m.action(mav_cmd::kGripper, {1, 0, 0, 0, 0, 0, 0});  // release
      from = drop + 1;
    }
    waypoints(m, trip.route, from, trip.route.points.size() - 1, frame, alt, speed);
    m.nav(mav_cmd::kLand, base, 0.0);
  }
  return plan_document(m, base, spec.max_speed_mps, spec.max_speed_mps, problem.no_fly, frame);
}

// ---------------------------------------------------------------------------------------------
// Routes

namespace {

nlohmann::json line_feature(const std::vector<geo::PointEN>& points, const geo::LocalFrame& frame,
                            nlohmann::json properties) {
  nlohmann::json coords = nlohmann::json::array();
  for (const auto& p : points) {
    const geo::Geodetic g = to_geodetic(frame, p);
    coords.push_back({geo::round_deg(g.lon_deg), geo::round_deg(g.lat_deg)});  // 1 cm: RFC 7946 precision
  }
  return {{"type", "Feature"},
          {"properties", std::move(properties)},
          {"geometry", {{"type", "LineString"}, {"coordinates", coords}}}};
}

// Consecutive segments of one kind as one LineString each.
void add_route(nlohmann::json& features, const Route& route, const geo::LocalFrame& frame,
               nlohmann::json base) {
  std::size_t i = 0;
  while (i < route.segments.size()) {
    std::size_t j = i;
    while (j + 1 < route.segments.size() && route.segments[j + 1].kind == route.segments[i].kind) ++j;
    std::vector<geo::PointEN> pts(route.points.begin() + static_cast<std::ptrdiff_t>(i),
                                  route.points.begin() + static_cast<std::ptrdiff_t>(j + 2));
    nlohmann::json props = base;
    props["kind"] = to_string(route.segments[i].kind);
    props["speed_mps"] = route.segments[i].speed_mps;
    features.push_back(line_feature(pts, frame, props));
    i = j + 1;
  }
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else
      out += c;
  }
  return out;
}

}  // namespace

nlohmann::json scan_routes_geojson(const ScanPlan& plan, const ScanProblem& problem) {
  nlohmann::json features = nlohmann::json::array();
  for (const auto& v : plan.vehicles)
    add_route(features, v.route, problem.frame, {{"vehicle", v.vehicle_id}});
  return {{"type", "FeatureCollection"}, {"features", features}};
}

nlohmann::json delivery_routes_geojson(const DeliveryPlan& plan, const DeliveryProblem& problem) {
  nlohmann::json features = nlohmann::json::array();
  for (const auto& v : plan.vehicles)
    for (std::size_t t = 0; t < v.trips.size(); ++t)
      add_route(features, v.trips[t].route, problem.frame, {{"vehicle", v.vehicle_id}, {"trip", t + 1}});
  auto point = [&](const DeliveryBody& b, nlohmann::json props) {
    const geo::Geodetic g = to_geodetic(problem.frame, b.position);
    props["body"] = b.id;
    props["p_body"] = b.p_body;
    return nlohmann::json{{"type", "Feature"},
                          {"properties", props},
                          {"geometry", {{"type", "Point"}, {"coordinates", {geo::round_deg(g.lon_deg), geo::round_deg(g.lat_deg)}}}}};
  };
  for (const auto& v : plan.vehicles)
    for (std::size_t t = 0; t < v.trips.size(); ++t)
      for (std::size_t k = 0; k < v.trips[t].bodies.size(); ++k)
        features.push_back(
            point(problem.bodies[v.trips[t].bodies[k]], {{"status", "served"},
                                                         {"vehicle", v.vehicle_id},
                                                         {"trip", t + 1},
                                                         {"served_s", v.trips[t].served_s[k]}}));
  for (const auto& u : plan.unreachable)
    features.push_back(point(problem.bodies[u.body], {{"status", "unreachable"}, {"reason", u.reason}}));
  return {{"type", "FeatureCollection"}, {"features", features}};
}

std::string routes_kml(const nlohmann::json& routes, const std::string& name) {
  std::ostringstream kml;
  kml.precision(10);
  kml << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml "
         "xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n"
      << "<name>" << xml_escape(name) << "</name>\n";
  for (const auto& f : routes["features"]) {
    const auto& p = f["properties"];
    std::string label;
    for (const auto& [k, v] : p.items())
      label += (label.empty() ? "" : ", ") + k + " " + (v.is_string() ? v.get<std::string>() : v.dump());
    kml << "<Placemark><name>" << xml_escape(label) << "</name>";
    const auto& g = f["geometry"];
    if (g["type"] == "LineString") {
      kml << "<LineString><tessellate>1</tessellate><coordinates>";
      for (const auto& c : g["coordinates"]) kml << c[0].get<double>() << ',' << c[1].get<double>() << ",0 ";
      kml << "</coordinates></LineString>";
    } else {
      kml << "<Point><coordinates>" << g["coordinates"][0].get<double>() << ','
          << g["coordinates"][1].get<double>() << ",0</coordinates></Point>";
    }
    kml << "</Placemark>\n";
  }
  kml << "</Document>\n</kml>\n";
  return kml.str();
}

// ---------------------------------------------------------------------------------------------
// Metrics and files

nlohmann::json to_json(const ScanPlan& plan) {
  const ScanMetrics& m = plan.metrics;
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& v : plan.vehicles)
    vehicles.push_back({{"id", v.vehicle_id},
                        {"route_length_m", v.route.length_m()},
                        {"sweep_length_m", v.route.length_m(SegmentKind::Sweep)},
                        {"flight_time_s", v.flight_time_s},
                        {"scan_time_s", v.scan_time_s},
                        {"scan_speed_mps", v.sweep.scan_speed_mps},
                        {"line_spacing_m", v.sweep.line_spacing_m},
                        {"usable_width_m", v.sweep.usable_width_m},
                        {"assigned_area_m2", bg::area(v.assigned)},
                        {"cells", v.cells},
                        {"lines", v.lines}});
  return {{"route_length_m", m.route_length_m},
          {"sweep_length_m", m.sweep_length_m},
          {"nominal_sweep_m", m.nominal_sweep_m},
          {"sweep_ratio", m.sweep_ratio},
          {"flight_time_s", m.max_flight_time_s},
          {"coverage", m.coverage},
          {"min_observation_s", m.min_observation_s},
          {"free_area_m2", m.free_area_m2},
          {"sweep_direction_deg", plan.sweep_direction_deg},
          {"ms", m.plan_ms},
          {"vehicles", vehicles}};
}

nlohmann::json to_json(const DeliveryPlan& plan, const DeliveryProblem& problem) {
  const DeliveryMetrics& m = plan.metrics;
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& v : plan.vehicles) {
    nlohmann::json trips = nlohmann::json::array();
    for (const auto& t : v.trips) {
      nlohmann::json bodies = nlohmann::json::array();
      for (std::size_t k = 0; k < t.bodies.size(); ++k)
        bodies.push_back({{"body", problem.bodies[t.bodies[k]].id}, {"served_s", t.served_s[k]}});
      trips.push_back(
          {{"start_s", t.start_s}, {"end_s", t.end_s}, {"length_m", t.route.length_m()}, {"bodies", bodies}});
    }
    vehicles.push_back({{"id", v.vehicle_id}, {"finish_s", v.finish_s}, {"trips", trips}});
  }
  nlohmann::json unreachable = nlohmann::json::array();
  for (const auto& u : plan.unreachable)
    unreachable.push_back({{"body", problem.bodies[u.body].id}, {"reason", u.reason}});
  return {{"makespan_s", m.makespan_s},
          {"total_length_m", m.total_length_m},
          {"served", m.served},
          {"unreachable", unreachable},
          {"legs", m.legs},
          {"ompl_legs", m.ompl_legs},
          {"ms", m.plan_ms},
          {"vehicles", vehicles}};
}

namespace {

void write(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file);
  out << text;
  if (!out) throw RuntimeFault(file.string() + ": cannot write");
}

}  // namespace

void write_scan_files(const std::filesystem::path& dir, const ScanPlan& plan, const ScanProblem& problem) {
  std::filesystem::create_directories(dir);
  // A vehicle the plan gives no lines stays on the ground: no mission file to upload to it (one
  // of a take-off and a landing would send a spare helicopter up for nothing).
  for (std::size_t v = 0; v < plan.vehicles.size(); ++v)
    if (!plan.vehicles[v].route.segments.empty())
      write(dir / ("scan-" + plan.vehicles[v].vehicle_id + ".plan"),
            scan_plan_file(plan, v, problem).dump(2));
  const nlohmann::json routes = scan_routes_geojson(plan, problem);
  write(dir / "scan-routes.geojson", routes.dump(2));
  write(dir / "scan-routes.kml", routes_kml(routes, "scan routes"));
}

void write_delivery_files(const std::filesystem::path& dir, const DeliveryPlan& plan,
                          const DeliveryProblem& problem) {
  std::filesystem::create_directories(dir);
  for (std::size_t v = 0; v < plan.vehicles.size(); ++v)
    write(dir / ("delivery-" + plan.vehicles[v].vehicle_id + ".plan"),
          delivery_plan_file(plan, v, problem).dump(2));
  const nlohmann::json routes = delivery_routes_geojson(plan, problem);
  write(dir / "delivery-routes.geojson", routes.dump(2));
  write(dir / "delivery-routes.kml", routes_kml(routes, "delivery routes"));
}

}  // namespace sar::planning
