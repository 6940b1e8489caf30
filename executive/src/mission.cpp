// Mission files: every key checked, every error with the file and its key path.
#include "mission.hpp"

#include <sar/geo/camera.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon_file.hpp>
#include <sar/report/map_picture.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/planning/plan_files.hpp>

#include <algorithm>
#include <fstream>

namespace sar::executive {

namespace {

namespace fs = std::filesystem;
using geo::Node;

fs::path existing_file(const Node& n, const std::string& key, const fs::path& base) {
  fs::path p = n.string(key);
  if (p.empty()) throw InputError(n.at(key) + ": empty file name");
  if (p.is_relative()) p = base / p;
  require_regular_file(p, n.at(key) + ": ");
  return fs::weakly_canonical(p);
}

geo::Geodetic geodetic(const Node& n, bool need_alt) {
  n.only({"lat", "lon", "alt_m"});
  geo::Geodetic g{n.number("lat", -90, 90), n.number("lon", -180, 180), 0.0};
  g.alt_m = need_alt ? n.number("alt_m", geo::kLowestGround_m, geo::kHighestGround_m)
                     : n.number("alt_m", geo::kLowestGround_m, geo::kHighestGround_m, 0.0);
  return g;
}

// A GeoJSON value: an inline object, or a file name relative to the mission.
std::string geojson_text(const nlohmann::json& value, const std::string& at, const fs::path& base,
                         std::string& source) {
  if (value.is_object()) {
    source = at;
    return value.dump();
  }
  if (!value.is_string()) throw InputError(at + ": expected a GeoJSON object or a file name");
  fs::path p = value.get<std::string>();
  if (p.is_relative()) p = base / p;
  require_regular_file(p, at + ": ");
  source = at + " (" + p.string() + ")";
  return geo::read_text_file(p);
}

PluginChoice plugin_choice(const Node& n, const std::string& fallback) {
  n.only({"plugin", "config"});
  PluginChoice c{n.string("plugin", fallback), nlohmann::json::object()};
  if (c.name.empty() || c.name.find_first_of("/\\.") != std::string::npos)
    throw InputError(n.at("plugin") + ": '" + c.name + "' must be a plain name (no path, no extension)");
  if (n.has("config")) {
    c.config = n.json()["config"];
    if (!c.config.is_object()) throw InputError(n.at("config") + ": expected an object");
  }
  return c;
}

planning::ScanConfig scan_config(const Node& n) {
  if (n.has("min_observation_s"))
    throw InputError(n.at("min_observation_s") + ": the minimum observation time is saliency.min_observation_s; "
                     "the scan guarantees it");
  n.only({"side_overlap", "observation_margin", "lean_margin_deg", "extend_lines", "shortest_sweeps"});
  planning::ScanConfig c;
  c.side_overlap = n.number("side_overlap", 0, 0.9, c.side_overlap);
  c.observation_margin = n.number("observation_margin", 0, 5, c.observation_margin);
  c.lean_margin_deg = n.number("lean_margin_deg", 0, 30, c.lean_margin_deg);
  c.extend_lines = n.boolean("extend_lines", c.extend_lines);
  c.shortest_sweeps = n.boolean("shortest_sweeps", c.shortest_sweeps);
  return c;
}

const std::set<std::string> kCameraKeys = {"thermal_camera", "colour_camera", "colour_offset_m", "ptu",
                                           "frame_rate_hz"};

// Excluded regions into the mission: every one for the map, those of kind no_fly for the routes too.
void add_excluded(const std::vector<geo::PolygonFeature>& features, const geo::LocalFrame& frame,
                  Mission& out, std::vector<geo::Polygon>& excluded_shapes,
                  std::vector<geo::PolygonFeature>& no_fly_features) {
  for (const auto& f : features) {
    excluded_shapes.insert(excluded_shapes.end(), f.shape.begin(), f.shape.end());
    if (geo::kind_of(f) == geo::kNoFlyKind) {
      for (const auto& p : f.shape) out.no_fly.push_back(p);
      no_fly_features.push_back(f);
    }
    out.excluded_geojson["features"].push_back(
        {{"type", "Feature"},
         {"properties", f.properties.is_object() ? f.properties : nlohmann::json::object()},
         {"geometry", geo::polygon_geometry(f.shape, frame)}});
  }
}

}  // namespace

double detection_number(const Mission& m, const std::string& key, double fallback) {
  double value = fallback;
  for (const nlohmann::json* keys : {&m.detection, &m.detector.config})
    if (keys->is_object() && keys->contains(key) && (*keys)[key].is_number())
      value = (*keys)[key].get<double>();
  return value;
}

Mission parse_mission(const nlohmann::json& doc, const std::string& source, const fs::path& base_dir) {
  const Node m(doc, source + ": mission");
  m.only({"name", "origin", "search_area", "excluded_regions", "vehicles", "scan", "detection", "saliency",
          "platform", "detector", "plugin_dirs", "delivery", "terrain", "basemap"});
  Mission out;
  out.name = m.string("name", "mission");
  // The name goes into every database, report and file title: a line of text, of a title's length.
  if (out.name.empty() || out.name.size() > 200 ||
      std::any_of(out.name.begin(), out.name.end(), [](unsigned char c) { return c < 0x20 || c == 0x7f; }))
    throw InputError(m.at("name") + ": '" + shown_in_message(out.name) +
                     "' is not a name (1-200 bytes of text, no control characters)");
  out.origin = geodetic(m.object("origin"), true);
  const geo::LocalFrame frame(out.origin);
  out.excluded_geojson = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
  std::vector<geo::Polygon> excluded_shapes;
  std::vector<geo::PolygonFeature> no_fly_features;  // to name the zone a home or base lies in

  // Search area (a platform that flies routes needs it: the plan stage says so) and excluded regions.
  if (m.has("search_area")) {
    std::string where;
    const std::string text = geojson_text(m.json()["search_area"], m.at("search_area"), base_dir, where);
    // GeoJSON, KML or a QGroundControl plan; a plan's geofence cuts the area, and excluded
    // regions drawn in the same file join the others.
    geo::SearchAreaPolygons area = geo::search_area_of(geo::parse_polygon_features(text, where, frame), where);
    out.area = std::move(area.area);
    out.area_geojson = {{"type", "FeatureCollection"},
                        {"features", {{{"type", "Feature"},
                                       {"properties", nlohmann::json::object()},
                                       {"geometry", geo::polygon_geometry(out.area, frame)}}}}};
    add_excluded(area.excluded, frame, out, excluded_shapes, no_fly_features);
  }
  const auto& excluded = m.array("excluded_regions");
  for (std::size_t i = 0; i < excluded.size(); ++i) {
    std::string where;
    const std::string at = m.at("excluded_regions[" + std::to_string(i) + "]");
    const std::string text = geojson_text(excluded[i], at, base_dir, where);
    std::vector<geo::PolygonFeature> features = geo::parse_polygon_features(text, where, frame);
    std::erase_if(features, [](const geo::PolygonFeature& f) { return !geo::is_exclusion(f); });  // a plan's survey
    add_excluded(features, frame, out, excluded_shapes, no_fly_features);
  }
  // Every candidate in an excluded region is dropped: an area they cover wholly would be flown
  // in full and could find no one, while its coverage read 100 %. Cracks narrower than a body
  // (regions drawn side by side that do not quite meet) leave no place either.
  if (!out.area.empty() && !excluded_shapes.empty()) {
    constexpr double kHalfBodyWidth_m = 0.25;
    double room_m2 = 0;
    for (const auto& left : geo::difference(out.area, geo::union_all(excluded_shapes)))
      room_m2 += geo::area_m2(geo::buffer(left, -kHalfBodyWidth_m));
    if (room_m2 <= 0.0)
      throw InputError((excluded.empty() ? m.at("search_area") : m.at("excluded_regions")) +
                       ": the excluded regions cover the whole search area (no place a body could lie is left)");
  }

  // Vehicles: the planner's keys (docs/planning.md) plus their cameras.
  const auto& list = m.array("vehicles");
  if (list.empty()) throw InputError(m.at("vehicles") + ": at least one vehicle is needed");
  nlohmann::json specs = nlohmann::json::array();
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].is_object()) throw InputError(m.at("vehicles[" + std::to_string(i) + "]") + ": expected an object");
    nlohmann::json spec = list[i];
    for (const auto& k : kCameraKeys) spec.erase(k);
    specs.push_back(spec);
  }
  const auto planned = planning::parse_vehicles({{"vehicles", specs}}, source + ": mission");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Node v(list[i], m.at("vehicles[" + std::to_string(i) + "]"));
    MissionVehicle mv;
    mv.spec = planned[i];
    mv.thermal_camera = existing_file(v, "thermal_camera", base_dir);
    mv.colour_camera = existing_file(v, "colour_camera", base_dir);
    try {
      (void)geo::Camera::load_yaml(mv.thermal_camera);
      (void)geo::Camera::load_yaml(mv.colour_camera);
    } catch (const InputError& e) {
      throw InputError(v.at("thermal_camera") + " / colour_camera: " + e.what());
    }
    const auto& off = v.array("colour_offset_m");
    if (!off.empty()) {
      if (off.size() != 3) throw InputError(v.at("colour_offset_m") + ": expected [forward, right, down] metres");
      for (int k = 0; k < 3; ++k) {
        if (!off[k].is_number() || std::abs(off[k].get<double>()) > 5)
          throw InputError(v.at("colour_offset_m") + "[" + std::to_string(k) + "]: expected a number within 5 m");
        mv.colour_offset_m[k] = off[k].get<double>();
      }
    }
    if (v.has("ptu")) {
      const Node p = v.object("ptu");
      p.only({"pan_deg", "tilt_deg"});
      mv.ptu = {geo::deg_to_rad(p.number("pan_deg", -180, 180, 0.0)),
                geo::deg_to_rad(p.number("tilt_deg", -90, 0, -90.0))};
    }
    mv.frame_rate_hz = v.number("frame_rate_hz", 1, 100, 25.0);
    const Eigen::Vector3d home_ned = frame.to_ned(mv.spec.home);
    if (const geo::PolygonFeature* zone = geo::feature_holding(no_fly_features, {home_ned.y(), home_ned.x()}))
      throw InputError(v.at("home") + ": lies inside no-fly zone " + geo::describe(*zone) +
                       ": it could not take off");
    out.vehicles.push_back(mv);
  }

  if (m.has("terrain")) {
    const Node t = m.object("terrain");
    t.only({"file", "altitude_datum", "geoid_offset_m", "spacing_m"});
    TerrainChoice c;
    c.file = existing_file(t, "file", base_dir);
    c.datum = {geo::vertical_datum_kind(t.string("altitude_datum", "ellipsoid"), t.at("altitude_datum")),
               t.number("geoid_offset_m", -200, 200, 0.0)};
    if (t.has("spacing_m")) c.spacing_m = t.number("spacing_m", 0.05, 1000);
    try {
      (void)geo::load_dem(c.file, frame, c.datum, c.spacing_m);  // checked before anything moves
    } catch (const InputError& e) {
      throw InputError(t.at("file") + ": " + e.what());
    }
    out.terrain = c;
  }
  if (m.has("basemap")) {
    out.basemap = existing_file(m, "basemap", base_dir);
    try {
      report::check_basemap(out.basemap);  // checked before anything flies: the map is drawn after landing
    } catch (const InputError& e) {
      throw InputError(m.at("basemap") + ": " + e.what());
    }
  }
  if (m.has("scan")) out.scan = scan_config(m.object("scan"));
  if (m.has("detection")) {
    out.detection = m.json()["detection"];
    if (!out.detection.is_object()) throw InputError(m.at("detection") + ": expected an object");
    // The plugin reads and checks the model when it is created, before anything moves; here the
    // file is found relative to the mission.
    if (const Node d = m.object("detection"); d.has("thermal_model"))
      out.detection["thermal_model"] = existing_file(d, "thermal_model", base_dir).string();
  }
  if (m.has("saliency")) {
    out.saliency = m.json()["saliency"];
    if (!out.saliency.is_object()) throw InputError(m.at("saliency") + ": expected an object");
    // The rule's keys here (the executive merges by them); the detector checks the rest.
    nlohmann::json rule = nlohmann::json::object();
    for (const auto& p : db::saliency_rule_parameters())
      if (out.saliency.contains(p.key)) rule[p.key] = out.saliency[p.key];
    geo::apply_parameters(db::saliency_rule_parameters(), rule, m.at("saliency"), out.saliency_rule);
  }
  if (!(out.saliency_rule.min_observation_s > 0))
    throw InputError(m.at("saliency.min_observation_s") +
                     ": a location is confirmed after that long in view: give a time above 0 s");
  out.scan.min_observation_s = out.saliency_rule.min_observation_s;
  if (!m.has("platform")) throw InputError(m.at("platform") + ": missing");
  out.platform = plugin_choice(m.object("platform"), "");
  if (out.platform.name.empty()) throw InputError(m.at("platform.plugin") + ": missing");
  out.detector = m.has("detector") ? plugin_choice(m.object("detector"), "body_detector")
                                   : PluginChoice{"body_detector", nlohmann::json::object()};
  // The scan credits time in view where the body detector does (its keys within their ranges: the
  // plugin refuses others by name when it is created).
  out.scan.frame_inset_m =
      out.detector.name == "body_detector"
          ? db::FrameInset::inset_m(
                std::clamp(detection_number(out, "body_length_m", db::FrameInset::kDefaultBodyLength_m), 0.2,
                           4.0),
                std::clamp(detection_number(out, "footprint_margin_m", db::FrameInset::kDefaultMargin_m), 0.0,
                           50.0))
          : 0.0;
  const auto& dirs = m.array("plugin_dirs");
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const std::string at = m.at("plugin_dirs[" + std::to_string(i) + "]");
    if (!dirs[i].is_string()) throw InputError(at + ": expected a directory name");
    fs::path d = dirs[i].get<std::string>();
    if (d.is_relative()) throw InputError(at + ": '" + d.string() + "' is relative; plugins load from absolute directories only");
    if (!fs::is_directory(d)) throw InputError(at + ": " + d.string() + ": no such directory");
    out.plugin_dirs.push_back(d);
  }

  if (m.has("delivery")) {
    const Node d = m.object("delivery");
    d.only({"base", "vehicles"});
    Mission::Delivery del;
    del.base = geodetic(d.object("base"), false);
    // Refused before take-off, as a home there is: after the scan no supplies could leave it.
    const Eigen::Vector3d base_ned = frame.to_ned(del.base);
    if (const geo::PolygonFeature* zone = geo::feature_holding(no_fly_features, {base_ned.y(), base_ned.x()}))
      throw InputError(d.at("base") + ": lies inside no-fly zone " + geo::describe(*zone) +
                       ": no delivery could take off from it");
    if (d.has("vehicles")) {
      del.vehicles = planning::parse_vehicles({{"vehicles", d.json()["vehicles"]}}, source + ": mission.delivery");
    } else {
      for (const auto& v : out.vehicles) del.vehicles.push_back(v.spec);
    }
    out.delivery = del;
  }
  return out;
}

std::string onboard_map_name(const std::string& vehicle_id) { return "saliency-" + vehicle_id + ".sqlite"; }

Mission read_mission(const fs::path& file) {
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw InputError(file.string() + ": a folder, not a mission file");
  // Syntax, numbers like 1e999 that overflow, nesting deeper than any mission's: all named.
  const nlohmann::json doc = geo::parse_json(geo::read_text_file(file), file.string());
  Mission m = parse_mission(doc, file.string(), fs::absolute(file).parent_path());
  m.file = fs::absolute(file);
  return m;
}

}  // namespace sar::executive
