// World files: a small validating reader (every key checked, every error with its key path).
#include "sar/sim/world.hpp"

#include <cmath>
#include <map>
#include <set>

#include "sar/geo/dem.hpp"
#include "sar/geo/error.hpp"
#include "sar/geo/geojson.hpp"
#include "sar/geo/json_node.hpp"

namespace sar::sim {
namespace {

using geo::enum_of;
using geo::Node;

const std::vector<std::pair<CoverClass, std::string>> kCoverNames = {
    {CoverClass::Grass, "grass"}, {CoverClass::Asphalt, "asphalt"}, {CoverClass::Gravel, "gravel"},
    {CoverClass::Trees, "trees"}, {CoverClass::Water, "water"},     {CoverClass::Roof, "roof"},
    {CoverClass::Sand, "sand"}};
const std::vector<std::pair<DistractorKind, std::string>> kDistractorNames = {
    {DistractorKind::Car, "car"},
    {DistractorKind::Animal, "animal"},
    {DistractorKind::WarmRoof, "warm_roof"},
    {DistractorKind::Fire, "fire"},
    {DistractorKind::Vent, "vent"}};

Eigen::Vector2d position(const Node& n, const geo::LocalFrame& frame) {
  const geo::Geodetic g{n.number("lat", -90, 90), n.number("lon", -180, 180), frame.origin().alt_m};
  const Eigen::Vector3d ned = frame.to_ned(g);
  return ned.head<2>();
}

}  // namespace

std::string to_string(CoverClass c) {
  for (const auto& [e, n] : kCoverNames)
    if (e == c) return n;
  throw InternalError("unknown CoverClass");
}

std::string to_string(DistractorKind k) {
  for (const auto& [e, n] : kDistractorNames)
    if (e == k) return n;
  throw InternalError("unknown DistractorKind");
}

const CoverAppearance& appearance(CoverClass c) {
  // Summer midday in southern Sweden: dark surfaces warm, water and shade cool.
  static const std::map<CoverClass, CoverAppearance> table = {
      {CoverClass::Grass, {22.0, 1.5, {60, 130, 80}, 18}},
      {CoverClass::Asphalt, {31.0, 1.0, {70, 70, 72}, 10}},
      {CoverClass::Gravel, {27.0, 1.5, {120, 135, 145}, 22}},
      {CoverClass::Trees, {19.0, 2.0, {40, 85, 45}, 25}},
      {CoverClass::Water, {14.0, 0.5, {95, 70, 45}, 6}},
      {CoverClass::Roof, {35.0, 1.0, {60, 60, 140}, 12}},
      {CoverClass::Sand, {28.0, 1.5, {150, 190, 205}, 15}}};
  return table.at(c);
}

ErrorModel ErrorModel::none() {
  ErrorModel e;
  e.gps_bias_sd_m = e.gps_noise_sd_m = e.gps_alt_noise_sd_m = 0.0;
  e.attitude_noise_sd_deg = e.ptu_noise_sd_deg = e.vibration_sd_deg = 0.0;
  e.mount_misalignment_deg = {0.0, 0.0, 0.0};
  e.state_time_offset_s = e.ptu_time_offset_s = 0.0;
  return e;
}

double World::ground_up_m(double north_m, double east_m) const {
  return terrain ? terrain->height_up_m(north_m, east_m) : ground_height_m;
}

geo::Clearance World::clearance_over_ground(const Eigen::Vector3d& a_ned_m, const Eigen::Vector3d& b_ned_m,
                                            double margin_m) const {
  if (terrain) return geo::clearance_over_posts(*terrain, a_ned_m, b_ned_m, margin_m);
  const Eigen::Vector3d& lower = a_ned_m.z() > b_ned_m.z() ? a_ned_m : b_ned_m;
  return {-lower.z() - ground_height_m, lower.head<2>()};
}

CoverClass World::cover_at(double north_m, double east_m) const {
  for (auto it = cover.rbegin(); it != cover.rend(); ++it)
    if (geo::contains(it->polygon, north_m, east_m)) return it->cover;
  return background;
}

World parse_world(const nlohmann::json& doc, const std::string& source, const std::filesystem::path& base_dir) {
  const Node root(doc, source + ": world");
  root.only({"origin", "terrain", "ground_cover", "bodies", "distractors", "error_model", "wind", "seed"});
  World w;
  const Node origin = root.object("origin");
  origin.only({"lat", "lon", "alt_m"});
  w.origin = {origin.number("lat", -90, 90), origin.number("lon", -180, 180),
              origin.number("alt_m", geo::kLowestGround_m, geo::kHighestGround_m)};
  const geo::LocalFrame frame(w.origin);
  w.seed = static_cast<std::uint32_t>(root.integer("seed", 0, 4294967295L, 1));

  if (root.has("terrain")) {
    const Node t = root.object("terrain");
    const std::string type = t.string("type");
    if (type == "flat") {
      t.only({"type", "height_m"});
      w.ground_height_m = t.number("height_m", geo::kLowestGround_m, geo::kHighestGround_m, 0.0);
    } else if (type == "grid") {
      t.only({"type", "south_west_north_m", "south_west_east_m", "spacing_m", "rows", "cols", "heights_m"});
      const long rows = t.integer("rows", 2, 100000), cols = t.integer("cols", 2, 100000);
      const auto& h = t.array("heights_m");
      if (h.size() != static_cast<std::size_t>(rows * cols))
        throw InputError(t.at("heights_m") + ": expected rows x cols = " + std::to_string(static_cast<long long>(rows * cols)) +
                         " heights, found " + std::to_string(h.size()));
      std::vector<double> heights;
      for (std::size_t i = 0; i < h.size(); ++i) {
        if (!h[i].is_number() || !std::isfinite(h[i].get<double>()))
          throw InputError(t.at("heights_m") + "[" + std::to_string(i) + "]: expected a finite number");
        heights.push_back(h[i].get<double>());
      }
      w.terrain.emplace(Eigen::Vector2d(t.number("south_west_north_m", -1e6, 1e6),
                                        t.number("south_west_east_m", -1e6, 1e6)),
                        t.number("spacing_m", 0.01, 1000), static_cast<int>(rows), static_cast<int>(cols),
                        std::move(heights));
    } else if (type == "dem") {
      // The same GeoTIFF a mission gives its detector (docs/world-format.md).
      t.only({"type", "file", "altitude_datum", "geoid_offset_m", "spacing_m"});
      std::filesystem::path file = t.string("file");
      if (file.is_relative()) file = base_dir / file;
      const geo::VerticalDatum datum{geo::vertical_datum_kind(t.string("altitude_datum", "ellipsoid"), t.at("altitude_datum")),
                                     t.number("geoid_offset_m", -200, 200, 0.0)};
      const std::optional<double> spacing =
          t.has("spacing_m") ? std::optional<double>(t.number("spacing_m", 0.05, 1000)) : std::nullopt;
      try {
        geo::TerrainGrid dem = geo::load_dem(file, frame, datum, spacing);
        // The simulator draws every post: a hole in the model is a hole in the world.
        const Eigen::Vector2d sw = dem.south_west_corner_m();
        for (int r = 0; r < dem.rows(); ++r)
          for (int c = 0; c < dem.cols(); ++c)
            if (!std::isfinite(dem.height_up_m(sw.x() + r * dem.spacing_m(), sw.y() + c * dem.spacing_m())))
              throw InputError("no height at post (" + std::to_string(r) + ", " + std::to_string(c) +
                               "): a world needs heights everywhere on its grid");
        w.terrain.emplace(std::move(dem));
      } catch (const InputError& e) {
        throw InputError(t.at("file") + ": " + e.what());
      }
    } else {
      throw InputError(t.at("type") + ": '" + type + "' is not flat, grid or dem");
    }
  }

  const auto& cover = root.array("ground_cover");
  for (std::size_t i = 0; i < cover.size(); ++i) {
    const std::string at = root.at("ground_cover") + "[" + std::to_string(i) + "]";
    const Node c(cover[i], at);
    c.only({"class", "polygon"});
    GroundCover g;
    g.cover = enum_of(kCoverNames, c.string("class"), c.at("class"));
    // The polygon is a GeoJSON Polygon geometry; the shared reader checks its rings.
    const auto features =
        geo::parse_polygon_features(c.object("polygon").json().dump(), c.at("polygon"), frame);
    if (features.at(0).shape.size() != 1) throw InputError(c.at("polygon") + ": expected one Polygon");
    g.polygon = features[0].shape[0];
    w.cover.push_back(std::move(g));
  }

  auto on_terrain = [&](const Eigen::Vector2d& p, const std::string& at) {
    if (w.terrain && !w.terrain->contains(p.x(), p.y()))
      throw InputError(at + ": lies outside the terrain grid");
  };
  std::set<std::string> ids;
  const auto& bodies = root.array("bodies");
  // Each is drawn into every frame that may see it: thousands would slow a flight to a frame a
  // second. A search world holds tens.
  constexpr std::size_t kMostObjects = 1000;
  if (bodies.size() > kMostObjects)
    throw InputError(root.at("bodies") + ": " + std::to_string(bodies.size()) + " bodies; at most " +
                     std::to_string(kMostObjects));
  if (root.has("distractors") && root.array("distractors").size() > kMostObjects)
    throw InputError(root.at("distractors") + ": " + std::to_string(root.array("distractors").size()) +
                     " distractors; at most " + std::to_string(kMostObjects));
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const std::string at = root.at("bodies") + "[" + std::to_string(i) + "]";
    const Node b(bodies[i], at);
    b.only({"id", "lat", "lon", "heading_deg", "kind", "temperature_c"});
    Body body;
    body.id = b.string("id", "body" + std::to_string(i + 1));
    if (!ids.insert(body.id).second) throw InputError(b.at("id") + ": '" + body.id + "' is used twice");
    body.position_ne_m = position(b, frame);
    body.heading_deg = b.number("heading_deg", -360, 360, 0.0);
    const std::string kind = b.string("kind", "person");
    if (kind != "person" && kind != "dummy")
      throw InputError(b.at("kind") + ": '" + kind + "' is not person or dummy");
    body.kind = kind == "person" ? BodyKind::Person : BodyKind::Dummy;
    body.temperature_c = b.number("temperature_c", -20, 45, kind == "person" ? 34.0 : 29.0);
    on_terrain(body.position_ne_m, at);
    w.bodies.push_back(std::move(body));
  }
  const auto& distractors = root.array("distractors");
  for (std::size_t i = 0; i < distractors.size(); ++i) {
    const std::string at = root.at("distractors") + "[" + std::to_string(i) + "]";
    const Node d(distractors[i], at);
    d.only({"lat", "lon", "kind", "length_m", "width_m", "heading_deg", "temperature_c"});
    Distractor x;
    x.position_ne_m = position(d, frame);
    x.kind = enum_of(kDistractorNames, d.string("kind"), d.at("kind"));
    x.length_m = d.number("length_m", 0.1, 100, 4.5);
    x.width_m = d.number("width_m", 0.1, 100, 1.8);
    x.heading_deg = d.number("heading_deg", -360, 360, 0.0);
    x.temperature_c = d.number("temperature_c", -20, 1000, 40.0);
    on_terrain(x.position_ne_m, at);
    w.distractors.push_back(x);
  }

  if (root.has("error_model")) {
    const Node e = root.object("error_model");
    e.only({"gps_bias_sd_m", "gps_bias_tau_s", "gps_noise_sd_m", "gps_alt_noise_sd_m",
            "attitude_noise_sd_deg", "ptu_noise_sd_deg", "vibration_sd_deg", "vibration_hz",
            "mount_misalignment_deg", "state_time_offset_s", "ptu_time_offset_s"});
    ErrorModel& m = w.errors;
    m.gps_bias_sd_m = e.number("gps_bias_sd_m", 0, 100, m.gps_bias_sd_m);
    m.gps_bias_tau_s = e.number("gps_bias_tau_s", 1, 1e6, m.gps_bias_tau_s);
    m.gps_noise_sd_m = e.number("gps_noise_sd_m", 0, 100, m.gps_noise_sd_m);
    m.gps_alt_noise_sd_m = e.number("gps_alt_noise_sd_m", 0, 100, m.gps_alt_noise_sd_m);
    m.attitude_noise_sd_deg = e.number("attitude_noise_sd_deg", 0, 10, m.attitude_noise_sd_deg);
    m.ptu_noise_sd_deg = e.number("ptu_noise_sd_deg", 0, 10, m.ptu_noise_sd_deg);
    m.vibration_sd_deg = e.number("vibration_sd_deg", 0, 10, m.vibration_sd_deg);
    m.vibration_hz = e.number("vibration_hz", 0, 100, m.vibration_hz);
    m.state_time_offset_s = e.number("state_time_offset_s", -1, 1, m.state_time_offset_s);
    m.ptu_time_offset_s = e.number("ptu_time_offset_s", -1, 1, m.ptu_time_offset_s);
    if (e.has("mount_misalignment_deg")) {
      const auto& a = e.json()["mount_misalignment_deg"];
      if (!a.is_array() || a.size() != 3)
        throw InputError(e.at("mount_misalignment_deg") + ": expected [roll, pitch, yaw]");
      for (int k = 0; k < 3; ++k) {
        if (!a[k].is_number() || std::abs(a[k].get<double>()) > 10)
          throw InputError(e.at("mount_misalignment_deg") + "[" + std::to_string(k) +
                           "]: expected a number in [-10, 10]");
        m.mount_misalignment_deg[k] = a[k].get<double>();
      }
    }
  }
  if (root.has("wind")) {
    const Node wn = root.object("wind");
    wn.only({"speed_mps", "from_deg", "gust_sd_mps"});
    w.wind.speed_mps = wn.number("speed_mps", 0, 30, w.wind.speed_mps);
    w.wind.from_deg = wn.number("from_deg", -360, 360, w.wind.from_deg);
    w.wind.gust_sd_mps = wn.number("gust_sd_mps", 0, 15, w.wind.gust_sd_mps);
  }
  return w;
}

World read_world(const std::filesystem::path& file) {
  return parse_world(geo::parse_json(geo::read_text_file(file), file.string()), file.string(), file.parent_path());
}

}  // namespace sar::sim
