// GeoJSON polygon features -> validated local polygons.
#include "sar/geo/geojson.hpp"
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>

#include "sar/geo/error.hpp"
#include "sar/geo/polygon_file.hpp"

namespace sar::geo {
namespace {

RingNE parse_ring(const nlohmann::json& ring, const LocalFrame& frame, const std::string& where) {
  if (!ring.is_array()) throw InputError(where + ": a ring must be an array of [lon, lat] positions");
  if (ring.size() > kMaxRingVertices + 1)  // the closing position repeats the first
    throw InputError(where + ": more than " + std::to_string(kMaxRingVertices) + " vertices in one ring");
  std::vector<Eigen::Vector2d> lonlat;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const auto& p = ring[i];
    if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number())
      throw InputError(where + ": position " + std::to_string(i) + " is not [lon, lat]");
    const double lon = p[0].get<double>(), lat = p[1].get<double>();
    if (!std::isfinite(lon) || !std::isfinite(lat))
      throw InputError(where + ": position " + std::to_string(i) + " is not finite");
    if (std::abs(lat) > 90 || std::abs(lon) > 180)
      throw InputError(where + ": position " + std::to_string(i) + " is out of range (lon " +
                       std::to_string(lon) + ", lat " + std::to_string(lat) + ")");
    lonlat.emplace_back(lon, lat);
  }
  if (lonlat.size() < 4 || lonlat.front() != lonlat.back())
    throw InputError(where + ": ring is not closed (the last position must repeat the first)");
  std::vector<std::pair<double, double>> distinct;
  for (std::size_t i = 0; i + 1 < lonlat.size(); ++i) distinct.emplace_back(lonlat[i].x(), lonlat[i].y());
  std::sort(distinct.begin(), distinct.end());  // n log n: a ring of 10^6 vertices is checked in a blink
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  if (distinct.size() < 3) throw InputError(where + ": ring has fewer than 3 distinct points");
  // Local metres are a tangent plane at the origin: far from it, areas and distances in them are
  // wrong (20 % at 5 000 km), so a polygon that far belongs to another map.
  constexpr double kFarthest_m = 100'000.0;
  RingNE ne;
  for (std::size_t i = 0; i < lonlat.size(); ++i) {
    const Eigen::Vector3d p = frame.to_ned({lonlat[i].y(), lonlat[i].x(), frame.origin().alt_m});
    if (!(p.head<2>().norm() <= kFarthest_m))
      throw InputError(where + ": position " + std::to_string(i) + " lies " +
                       std::to_string(p.head<2>().norm() / 1000.0) + " km from the origin (" +
                       format_number(frame.origin().lat_deg) + ", " + format_number(frame.origin().lon_deg) +
                       "); at most " + format_number(kFarthest_m / 1000.0) + " km");
    ne.emplace_back(p.x(), p.y());
  }
  return ne;
}

Polygon parse_polygon(const nlohmann::json& rings, const LocalFrame& frame, const std::string& where) {
  if (!rings.is_array() || rings.empty())
    throw InputError(where + ": a Polygon needs at least its outer ring");
  const RingNE outer = parse_ring(rings[0], frame, where + " ring 0");
  std::vector<RingNE> holes;
  for (std::size_t r = 1; r < rings.size(); ++r)
    holes.push_back(parse_ring(rings[r], frame, where + " ring " + std::to_string(r)));
  Polygon polygon = make_polygon(outer, holes, where);
  if (area_m2(polygon) < 1.0) throw InputError(where + ": polygon has (almost) zero area (under 1 m2)");
  return polygon;
}

PolygonFeature parse_feature(const nlohmann::json& f, const LocalFrame& frame, const std::string& where) {
  if (!f.is_object() || !f.contains("geometry") || !f["geometry"].is_object())
    throw InputError(where + ": no geometry");
  const auto& g = f["geometry"];
  const std::string type = g.value("type", "");
  PolygonFeature out;
  out.where = where;
  out.properties =
      f.contains("properties") && f["properties"].is_object() ? f["properties"] : nlohmann::json::object();
  // A kind that is not a name (a number, a list) would silently read as no kind: the search area,
  // or a "custom" region, where the operator meant something else.
  // (null is what QGIS writes for an empty field: no kind.)
  if (out.properties.contains("kind") && !out.properties["kind"].is_string() && !out.properties["kind"].is_null())
    throw InputError(where + ": properties.kind: " + std::string(out.properties["kind"].type_name()) +
                     " where a name is due (docs/operator-files.md)");
  // "Water" or "no-fly" is what the operator meant by water and no_fly, not an area of their own.
  if (out.properties.contains("kind") && out.properties["kind"].is_string())
    out.properties["kind"] = canonical_kind(out.properties["kind"].get<std::string>());
  out.geometry = g;
  if (!g.contains("coordinates")) throw InputError(where + ": geometry has no coordinates");
  if (type == "Polygon") {
    out.shape.push_back(parse_polygon(g["coordinates"], frame, where));
  } else if (type == "MultiPolygon") {
    if (!g["coordinates"].is_array() || g["coordinates"].empty())
      throw InputError(where + ": a MultiPolygon needs polygons");
    for (std::size_t k = 0; k < g["coordinates"].size(); ++k)
      out.shape.push_back(parse_polygon(g["coordinates"][k], frame, where + " polygon " + std::to_string(k)));
    if (const std::string reason = invalidity_reason(out.shape); !reason.empty())
      throw InputError(where + ": invalid MultiPolygon: " + reason);
  } else {
    throw InputError(where + ": geometry type '" + type + "' is not Polygon or MultiPolygon");
  }
  return out;
}

}  // namespace

namespace {

// A member of the wrong JSON type (a number where a name is due) makes nlohmann throw from deep
// inside a reader: whatever a reader of GeoJSON meets is the file's fault, named as such.
template <typename F>
auto naming_type_errors(const std::string& source, F&& read) {
  try {
    return read();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": not the GeoJSON expected (" + e.what() + ")");
  }
}

std::vector<PolygonFeature> parse_polygon_features_of(const std::string& text, const std::string& source,
                                                      const LocalFrame& frame);
Geodetic first_position_of(const std::string& text, const std::string& source, double alt_m);

}  // namespace

std::vector<PolygonFeature> parse_polygon_features(const std::string& text, const std::string& source,
                                                   const LocalFrame& frame) {
  return naming_type_errors(source, [&] { return parse_polygon_features_of(text, source, frame); });
}

Geodetic first_position(const std::string& text, const std::string& source, double alt_m) {
  return naming_type_errors(source, [&] { return first_position_of(text, source, alt_m); });
}

namespace {
std::vector<PolygonFeature> parse_polygon_features_of(const std::string& text, const std::string& source,
                                                      const LocalFrame& frame) {
  const nlohmann::json doc = polygons_as_geojson(text, source);
  const std::string type = doc.is_object() ? doc.value("type", "") : "";
  std::vector<PolygonFeature> out;
  if (type == "FeatureCollection") {
    if (!doc.contains("features") || !doc["features"].is_array())
      throw InputError(source + ": a FeatureCollection needs a 'features' array");
    const auto& features = doc["features"];
    for (std::size_t i = 0; i < features.size(); ++i)
      out.push_back(parse_feature(features[i], frame, source + ": feature " + std::to_string(i)));
  } else if (type == "Feature") {
    out.push_back(parse_feature(doc, frame, source + ": feature 0"));
  } else if (type == "Polygon" || type == "MultiPolygon") {
    out.push_back(parse_feature({{"geometry", doc}}, frame, source + ": feature 0"));
  } else {
    throw InputError(source + ": expected a GeoJSON FeatureCollection, Feature, Polygon or MultiPolygon");
  }
  return out;
}
}  // namespace

std::string describe(const PolygonFeature& feature) {
  const auto name = feature.properties.find("name");
  if (name == feature.properties.end() || !name->is_string() || name->get<std::string>().empty())
    return feature.where;
  return feature.where + " ('" + name->get<std::string>().substr(0, 80) + "')";
}

const PolygonFeature* feature_holding(const std::vector<PolygonFeature>& features, const PointEN& point) {
  for (const PolygonFeature& f : features)
    if (boost::geometry::within(point, f.shape)) return &f;
  return nullptr;
}

double round_deg(double deg) { return std::round(deg * 1e7) / 1e7; }

std::vector<std::array<double, 2>> lonlat_ring(const Polygon::ring_type& ring, bool counterclockwise,
                                               const LocalFrame& frame) {
  std::vector<PointEN> points(ring.begin(), ring.end());
  // Boost.Geometry's rings are clockwise (x east, y north): its area is positive for those.
  if ((boost::geometry::area(ring) > 0) == counterclockwise) std::reverse(points.begin(), points.end());
  std::vector<std::array<double, 2>> out;
  for (const auto& p : points) {
    const Geodetic g = frame.to_geodetic({p.y(), p.x(), 0.0});
    out.push_back({round_deg(g.lon_deg), round_deg(g.lat_deg)});
  }
  return out;
}

nlohmann::json polygon_geometry(const MultiPolygon& shape, const LocalFrame& frame) {
  auto ring = [&](const Polygon::ring_type& r, bool counterclockwise) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& p : lonlat_ring(r, counterclockwise, frame)) out.push_back({p[0], p[1]});
    return out;
  };
  nlohmann::json polygons = nlohmann::json::array();
  for (const auto& p : shape) {
    nlohmann::json rings = nlohmann::json::array({ring(p.outer(), true)});
    for (const auto& hole : p.inners()) rings.push_back(ring(hole, false));
    polygons.push_back(rings);
  }
  if (polygons.size() == 1) return {{"type", "Polygon"}, {"coordinates", polygons[0]}};
  return {{"type", "MultiPolygon"}, {"coordinates", polygons}};
}

std::string read_text_file(const std::filesystem::path& file) {
  // A polygon file is kilobytes; /dev/zero, a FIFO or a directory would read for ever or as nothing.
  constexpr std::uintmax_t kMaxBytes = 256u << 20;
  std::error_code ec;
  require_regular_file(file);
  const std::uintmax_t bytes = std::filesystem::file_size(file, ec);
  if (ec || bytes > kMaxBytes)
    throw InputError(file.string() + ": " + (ec ? "cannot read its size" : std::to_string(bytes >> 20) + " MiB; at most 256 MiB is read"));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  if (bytes > 0 && ss.str().empty()) throw InputError(file.string() + ": cannot read");
  return ss.str();
}

namespace {
PointFeature parse_point_feature(const nlohmann::json& f, const std::string& where) {
  if (!f.is_object() || f.value("type", "") != "Feature") throw InputError(where + ": not a GeoJSON Feature");
  const nlohmann::json& g = f.contains("geometry") ? f["geometry"] : nlohmann::json();
  if (!g.is_object() || g.value("type", "") != "Point")
    throw InputError(where + ": its geometry is not a Point");
  const nlohmann::json& c = g.contains("coordinates") ? g["coordinates"] : nlohmann::json();
  if (!c.is_array() || c.size() < 2 || c.size() > 3 || !c[0].is_number() || !c[1].is_number())
    throw InputError(where + ": coordinates are not a [lon, lat] position");
  PointFeature p;
  p.lon_deg = c[0].get<double>();
  p.lat_deg = c[1].get<double>();
  if (!(std::abs(p.lat_deg) <= 90 && std::abs(p.lon_deg) <= 180))
    throw InputError(where + ": latitude " + format_number(p.lat_deg) + ", longitude " +
                     format_number(p.lon_deg) + " is outside [-90, 90] x [-180, 180]");
  const nlohmann::json props =
      f.contains("properties") && !f["properties"].is_null() ? f["properties"] : nlohmann::json::object();
  const Node n(props, where + ": properties");
  // Each body one id (a second body without one would be taken for the first), a kind the
  // evaluation knows (a "car" would have been counted a person).
  p.id = n.string("id");
  if (p.id.empty()) throw InputError(n.at("id") + ": empty");
  p.kind = n.string("kind", "person");
  if (p.kind != "person" && p.kind != "dummy")
    throw InputError(n.at("kind") + ": '" + p.kind.substr(0, 40) + "' is not person or dummy");
  return p;
}
}  // namespace

std::vector<PointFeature> read_point_features(const std::filesystem::path& file) {
  const std::string source = file.string();
  const nlohmann::json doc = parse_json(read_text_file(file), source);
  if (!doc.is_object() || doc.value("type", "") != "FeatureCollection" || !doc.contains("features") ||
      !doc["features"].is_array())
    throw InputError(source + ": not a GeoJSON FeatureCollection with a 'features' array");
  std::vector<PointFeature> out;
  std::set<std::string> ids;
  for (std::size_t i = 0; i < doc["features"].size(); ++i) {
    const std::string where = source + ": feature " + std::to_string(i);
    PointFeature p = parse_point_feature(doc["features"][i], where);
    if (!ids.insert(p.id).second) throw InputError(where + ": id '" + p.id.substr(0, 40) + "' given twice");
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<PolygonFeature> read_polygon_features(const std::filesystem::path& file,
                                                  const LocalFrame& frame) {
  return parse_polygon_features(read_text_file(file), file.string(), frame);
}

namespace {
Geodetic first_position_of(const std::string& text, const std::string& source, double alt_m) {
  const nlohmann::json doc = polygons_as_geojson(text, source);
  const nlohmann::json* g = &doc;
  if (doc.is_object() && doc.value("type", "") == "FeatureCollection" && doc.contains("features") &&
      doc["features"].is_array() && !doc["features"].empty())
    g = &doc["features"][0];
  if (g->is_object() && g->value("type", "") == "Feature" && g->contains("geometry")) g = &(*g)["geometry"];
  const nlohmann::json* p = g->is_object() && g->contains("coordinates") ? &(*g)["coordinates"] : nullptr;
  while (p && p->is_array() && !p->empty() && (*p)[0].is_array()) p = &(*p)[0];
  if (!p || !p->is_array() || p->size() < 2 || !(*p)[0].is_number() || !(*p)[1].is_number())
    throw InputError(source + ": no [lon, lat] position found");
  Geodetic origin{(*p)[1].get<double>(), (*p)[0].get<double>(), alt_m};
  validate_geodetic(origin, source + ": first position");
  return origin;
}
}  // namespace

}  // namespace sar::geo
