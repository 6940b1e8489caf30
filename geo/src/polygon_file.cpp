// KML and QGroundControl plans -> GeoJSON features; the search area an operator's file states.
#include "sar/geo/polygon_file.hpp"

#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/json_node.hpp>

#include <pugixml.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace bg = boost::geometry;

namespace sar::geo {
namespace {

using LonLat = std::array<double, 2>;
using Ring = std::vector<LonLat>;

constexpr std::size_t kMaxVertices = kMaxRingVertices;

void check_position(double lon, double lat, const std::string& where) {
  if (!std::isfinite(lon) || !std::isfinite(lat) || std::abs(lat) > 90 || std::abs(lon) > 180)
    throw InputError(where + ": position (lon " + std::to_string(lon) + ", lat " + std::to_string(lat) +
                     ") is not a longitude and latitude");
}

nlohmann::json ring_json(Ring ring) {
  if (!ring.empty() && ring.front() != ring.back()) ring.push_back(ring.front());
  nlohmann::json out = nlohmann::json::array();
  for (const auto& p : ring) out.push_back({p[0], p[1]});
  return out;
}

nlohmann::json feature(const std::vector<std::vector<Ring>>& polygons, const std::string& name, const std::string& kind) {
  nlohmann::json properties = nlohmann::json::object();
  if (!name.empty()) properties["name"] = name;
  if (!kind.empty()) properties["kind"] = kind;
  nlohmann::json coordinates = nlohmann::json::array();
  for (const auto& rings : polygons) {
    nlohmann::json p = nlohmann::json::array();
    for (const auto& r : rings) p.push_back(ring_json(r));
    coordinates.push_back(p);
  }
  nlohmann::json geometry = polygons.size() == 1
                                ? nlohmann::json{{"type", "Polygon"}, {"coordinates", coordinates[0]}}
                                : nlohmann::json{{"type", "MultiPolygon"}, {"coordinates", coordinates}};
  return {{"type", "Feature"}, {"properties", properties}, {"geometry", geometry}};
}

nlohmann::json collection(nlohmann::json features) {
  return {{"type", "FeatureCollection"}, {"features", std::move(features)}};
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// ------------------------------------------------------------------------------------------------
// KML (OGC 07-147r2): Placemark > [MultiGeometry >]* Polygon > outer/innerBoundaryIs > LinearRing.

// Element names without a namespace prefix ("kml:Polygon" is a Polygon).
std::string_view local_name(const pugi::xml_node& n) {
  std::string_view s = n.name();
  const std::size_t colon = s.find(':');
  return colon == std::string_view::npos ? s : s.substr(colon + 1);
}

pugi::xml_node child(const pugi::xml_node& n, std::string_view name) {
  for (pugi::xml_node c = n.first_child(); c; c = c.next_sibling())
    if (c.type() == pugi::node_element && local_name(c) == name) return c;
  return {};
}

// Every element called `name` under `root`, in document order, without recursion (a hostile file
// nests deeper than any stack).
std::vector<pugi::xml_node> descendants(const pugi::xml_node& root, std::string_view name) {
  std::vector<pugi::xml_node> out;
  pugi::xml_node n = root.first_child();
  while (n) {
    if (n.type() == pugi::node_element && local_name(n) == name) out.push_back(n);
    if (n.first_child()) {
      n = n.first_child();
      continue;
    }
    while (n && n != root && !n.next_sibling()) n = n.parent();
    if (!n || n == root) break;
    n = n.next_sibling();
  }
  return out;
}

std::string text_of(const pugi::xml_node& n) { return n ? std::string(n.child_value()) : std::string(); }

// "lon,lat[,alt]" tuples separated by white space.
Ring coordinates(const pugi::xml_node& ring, const std::string& where) {
  const pugi::xml_node c = child(ring, "coordinates");
  if (!c) throw InputError(where + ": a LinearRing without <coordinates>");
  const std::string text = c.child_value();
  Ring out;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i == text.size()) break;
    std::size_t end = i;
    while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end]))) ++end;
    const std::string_view tuple(text.data() + i, end - i);
    const std::string at = where + " <coordinates> tuple " + std::to_string(out.size());
    std::array<double, 3> v{0, 0, 0};
    std::size_t n = 0, from = 0;
    while (true) {
      const std::size_t comma = std::min(tuple.find(',', from), tuple.size());
      if (n == 3) throw InputError(at + ": '" + std::string(tuple.substr(0, 60)) + "' has more than lon,lat,alt");
      const auto [ptr, ec] = std::from_chars(tuple.data() + from, tuple.data() + comma, v[n]);
      if (ec != std::errc() || ptr != tuple.data() + comma)
        throw InputError(at + ": '" + std::string(tuple.substr(0, 60)) + "' is not lon,lat[,alt]");
      ++n;
      if (comma == tuple.size()) break;
      from = comma + 1;
    }
    if (n < 2) throw InputError(at + ": '" + std::string(tuple.substr(0, 60)) + "' is not lon,lat[,alt]");
    check_position(v[0], v[1], at);
    out.push_back({v[0], v[1]});
    if (out.size() > kMaxVertices + 1)  // the closing position repeats the first
      throw InputError(where + ": more than " + std::to_string(kMaxVertices) + " vertices in one ring");
    i = end;
  }
  if (out.size() < 3) throw InputError(where + ": a ring needs at least 3 positions, got " + std::to_string(out.size()));
  return out;
}

std::vector<Ring> kml_polygon(const pugi::xml_node& polygon, const std::string& where) {
  int outers = 0;
  for (pugi::xml_node b = polygon.first_child(); b; b = b.next_sibling())
    outers += b.type() == pugi::node_element && local_name(b) == "outerBoundaryIs";
  if (outers > 1) throw InputError(where + ": " + std::to_string(outers) + " <outerBoundaryIs>; a Polygon has one (use a MultiGeometry)");
  const pugi::xml_node outer = child(child(polygon, "outerBoundaryIs"), "LinearRing");
  if (!outer) throw InputError(where + ": a Polygon without <outerBoundaryIs><LinearRing>");
  std::vector<Ring> rings{coordinates(outer, where + " outerBoundaryIs")};
  int inner = 0;
  for (pugi::xml_node b = polygon.first_child(); b; b = b.next_sibling()) {
    if (b.type() != pugi::node_element || local_name(b) != "innerBoundaryIs") continue;
    for (pugi::xml_node r = b.first_child(); r; r = r.next_sibling())
      if (r.type() == pugi::node_element && local_name(r) == "LinearRing")
        rings.push_back(coordinates(r, where + " innerBoundaryIs " + std::to_string(inner++)));
  }
  return rings;
}

// properties.kind: ExtendedData's "kind" (Data or a schema's SimpleData), else (also when that is
// blank, as an empty attribute column exports) a kind the name names.
std::string kml_kind(const pugi::xml_node& placemark, const std::string& name) {
  auto given = [](const std::string& text) { return text.find_first_not_of(" \t\r\n") != std::string::npos; };
  if (const pugi::xml_node data = child(placemark, "ExtendedData")) {
    for (const auto& d : descendants(data, "Data"))
      if (std::string_view(d.attribute("name").value()) == "kind" && given(text_of(child(d, "value"))))
        return text_of(child(d, "value"));
    for (const auto& d : descendants(data, "SimpleData"))
      if (std::string_view(d.attribute("name").value()) == "kind" && given(text_of(d))) return text_of(d);
  }
  // Whole words only: "Waterloo meadow" and "Broadway park" are areas to search, not water and road.
  std::vector<std::string> words;
  std::string word;
  for (const char c : lower(name) + " ") {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      word += c;
    } else if (!word.empty()) {
      words.push_back(std::move(word));
      word.clear();
    }
  }
  for (std::size_t i = 0; i < words.size(); ++i)
    if (words[i] == "nofly" || (words[i] == "no" && i + 1 < words.size() && words[i + 1] == "fly"))
      return kNoFlyKind;
  for (const std::string& w : words)
    for (const char* kind : {"water", "building", "road"})
      if (w == kind || w == std::string(kind) + "s") return kind;
  return {};
}

nlohmann::json kml_as_geojson(const std::string& text, const std::string& source,
                              pugi::xml_encoding encoding = pugi::encoding_auto) {
  pugi::xml_document doc;
  // Default parsing: no DTD entities are expanded and nothing is fetched, so no XML bomb.
  const pugi::xml_parse_result parsed = doc.load_buffer(text.data(), text.size(), pugi::parse_default, encoding);
  if (!parsed) {
    const auto line = 1 + std::count(text.begin(), text.begin() + std::min<std::ptrdiff_t>(parsed.offset, text.size()), '\n');
    throw InputError(source + ": line " + std::to_string(line) + ": not well-formed XML (" + parsed.description() + ")");
  }
  const pugi::xml_node root = doc.document_element();
  if (local_name(root) != "kml")
    throw InputError(source + ": XML whose root is <" + std::string(root.name()) + ">, not <kml>");
  nlohmann::json features = nlohmann::json::array();
  const std::vector<pugi::xml_node> placemarks = descendants(root, "Placemark");
  for (std::size_t i = 0; i < placemarks.size(); ++i) {
    const std::string name = text_of(child(placemarks[i], "name"));
    const std::string shown = name.size() > 60 ? name.substr(0, 57) + "..." : name;  // messages stay readable
    const std::string where = source + ": Placemark " + std::to_string(i) + (name.empty() ? "" : " '" + shown + "'");
    const std::string kind = kml_kind(placemarks[i], name);
    try {
      (void)nlohmann::json({name, kind}).dump();  // both go on as JSON (the map, the reports): UTF-8 only
    } catch (const nlohmann::json::exception&) {
      throw InputError(source + ": Placemark " + std::to_string(i) + ": its name or kind is not UTF-8 text");
    }
    std::vector<std::vector<Ring>> polygons;
    const std::vector<pugi::xml_node> found = descendants(placemarks[i], "Polygon");
    for (std::size_t k = 0; k < found.size(); ++k)
      polygons.push_back(kml_polygon(found[k], where + " Polygon " + std::to_string(k)));
    if (!polygons.empty()) features.push_back(feature(polygons, name, kind));
  }
  if (features.empty()) throw InputError(source + ": a KML file without any Placemark holding a Polygon");
  return collection(std::move(features));
}

// ------------------------------------------------------------------------------------------------
// QGroundControl .plan (JSON): positions are [lat, lon], rings open.

Ring plan_ring(const nlohmann::json& polygon, const std::string& where) {
  if (!polygon.is_array()) throw InputError(where + ": expected an array of [lat, lon]");
  if (polygon.size() > kMaxVertices) throw InputError(where + ": more than " + std::to_string(kMaxVertices) + " vertices");
  Ring out;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const auto& p = polygon[i];
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number())
      throw InputError(at + ": expected [lat, lon]");
    check_position(p[1].get<double>(), p[0].get<double>(), at);
    out.push_back({p[1].get<double>(), p[0].get<double>()});
  }
  if (out.size() < 3) throw InputError(where + ": a polygon needs at least 3 positions, got " + std::to_string(out.size()));
  return out;
}

// A geofence circle as a polygon of 72 geodesic points (the chord error is 0.1 % of the radius).
Ring circle(const Node& c) {
  const Node circle = c.object("circle");
  const auto& centre = circle.array("center");
  if (centre.size() < 2 || !centre[0].is_number() || !centre[1].is_number())
    throw InputError(circle.at("center") + ": expected [lat, lon]");
  const Geodetic at{centre[0].get<double>(), centre[1].get<double>(), 0.0};
  check_position(at.lon_deg, at.lat_deg, circle.at("center"));
  const double radius_m = circle.number("radius", 0.5, 100'000.0);
  Ring out;
  for (int k = 0; k < 72; ++k) {
    const Geodetic p = geodesic_direct(at, -5.0 * k, radius_m);  // counterclockwise
    out.push_back({p.lon_deg, p.lat_deg});
  }
  return out;
}

nlohmann::json plan_as_geojson(const nlohmann::json& doc, const std::string& source) {
  const Node plan(doc, source + ": plan");
  nlohmann::json features = nlohmann::json::array();
  if (plan.has("mission")) {
    const Node mission = plan.object("mission");
    const auto& items = mission.array("items");
    for (std::size_t i = 0; i < items.size(); ++i) {
      const Node item(items[i], mission.at("items[" + std::to_string(i) + "]"));
      if (item.string("type", "") != "ComplexItem" || lower(item.string("complexItemType", "")) != "survey") continue;
      features.push_back(feature({{plan_ring(item.array("polygon"), item.at("polygon"))}}, "survey " + std::to_string(i),
                                 kSearchAreaKind));
    }
  }
  if (plan.has("geoFence")) {
    const Node fence = plan.object("geoFence");
    const auto& polygons = fence.array("polygons");
    for (std::size_t i = 0; i < polygons.size(); ++i) {
      const Node p(polygons[i], fence.at("polygons[" + std::to_string(i) + "]"));
      const bool inclusion = p.boolean("inclusion", true);
      features.push_back(feature({{plan_ring(p.array("polygon"), p.at("polygon"))}},
                                 std::string(inclusion ? "inclusion" : "exclusion") + " polygon " + std::to_string(i),
                                 inclusion ? kAreaLimitKind : kNoFlyKind));
    }
    const auto& circles = fence.array("circles");
    for (std::size_t i = 0; i < circles.size(); ++i) {
      const Node c(circles[i], fence.at("circles[" + std::to_string(i) + "]"));
      const bool inclusion = c.boolean("inclusion", true);
      features.push_back(feature({{circle(c)}}, std::string(inclusion ? "inclusion" : "exclusion") + " circle " + std::to_string(i),
                                 inclusion ? kAreaLimitKind : kNoFlyKind));
    }
  }
  if (features.empty())
    throw InputError(source + ": a QGroundControl plan with no survey polygon and no geofence polygon or circle");
  return collection(std::move(features));
}

}  // namespace

nlohmann::json polygons_as_geojson(const std::string& text, const std::string& source) {
  std::size_t first = text.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;  // a UTF-8 byte order mark
  while (first < text.size() && std::isspace(static_cast<unsigned char>(text[first]))) ++first;
  if (first < text.size() && text[first] == '<') return kml_as_geojson(text, source);
  // UTF-16 or UTF-32 XML (a byte order mark, or zero bytes among the first): pugixml reads those
  // encodings. Its first character that is not blank is "<"; the zero bytes are the wide units' rest.
  const bool wide = text.rfind("\xFF\xFE", 0) == 0 || text.rfind("\xFE\xFF", 0) == 0 ||
                    text.find('\0') < std::min<std::size_t>(text.size(), 4);
  if (wide) {
    std::size_t k = text.rfind("\xFF\xFE", 0) == 0 || text.rfind("\xFE\xFF", 0) == 0 ? 2 : 0;
    if (text.rfind(std::string_view("\xFF\xFE\0\0", 4), 0) == 0) k = 4;  // UTF-32 LE's mark
    if (text.rfind(std::string_view("\0\0\xFE\xFF", 4), 0) == 0) k = 4;  // UTF-32 BE's
    while (k < text.size() && (text[k] == '\0' || std::isspace(static_cast<unsigned char>(text[k])))) ++k;
    if (k < text.size() && text[k] == '<') {
      // pugixml tells the encoding from a mark or from "<?" first; blanks before that hide it.
      const auto z = [&](std::size_t i) { return i < text.size() && text[i] == '\0'; };
      const bool marked = text.rfind("\xFF\xFE", 0) == 0 || text.rfind("\xFE\xFF", 0) == 0 ||
                          text.rfind(std::string_view("\0\0\xFE\xFF", 4), 0) == 0;
      const pugi::xml_encoding encoding = marked                       ? pugi::encoding_auto
                                          : z(0) && z(1) && z(2)       ? pugi::encoding_utf32_be
                                          : z(1) && z(2) && z(3)       ? pugi::encoding_utf32_le
                                          : z(0)                       ? pugi::encoding_utf16_be
                                                                       : pugi::encoding_utf16_le;
      return kml_as_geojson(text, source, encoding);
    }
  }
  nlohmann::json doc = parse_json(text, source);
  try {
    if (doc.is_object() && doc.contains("fileType") && doc["fileType"] == "Plan") return plan_as_geojson(doc, source);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": not the QGroundControl plan expected (" + e.what() + ")");
  }
  return doc;
}

SearchAreaPolygons search_area_of(const std::vector<PolygonFeature>& features, const std::string& source) {
  std::vector<Polygon> area, limits, no_fly;
  SearchAreaPolygons out;
  for (const auto& f : features) {
    const std::string kind = kind_of(f);
    if (kind == kAreaLimitKind) {
      limits.insert(limits.end(), f.shape.begin(), f.shape.end());
    } else if (std::find(std::begin(kExcludedKinds), std::end(kExcludedKinds), kind) == std::end(kExcludedKinds)) {
      // No kind, search_area, or a kind of the operator's own ("sector B"): the area, as an area
      // file has always been read.
      area.insert(area.end(), f.shape.begin(), f.shape.end());
    } else {
      out.excluded.push_back(f);
      if (kind == kNoFlyKind) no_fly.insert(no_fly.end(), f.shape.begin(), f.shape.end());
    }
  }
  out.area = union_all(area);
  out.no_fly = union_all(no_fly);
  if (!limits.empty()) {
    MultiPolygon cut;
    bg::intersection(out.area, union_all(limits), cut);
    out.area = std::move(cut);
  }
  if (out.area.empty() || area_m2(out.area) < 1.0)
    throw InputError(source + (limits.empty() ? ": no search area polygon" : ": no search area is left inside the geofence"));
  return out;
}

std::string canonical_kind(const std::string& drawn) {
  std::string k;
  for (const char c : drawn) {
    const auto u = static_cast<unsigned char>(c);
    k += c == '-' || std::isspace(u) ? '_' : static_cast<char>(std::tolower(u));
  }
  const auto first = k.find_first_not_of('_'), last = k.find_last_not_of('_');
  k = first == std::string::npos ? std::string() : k.substr(first, last - first + 1);
  for (const char* known : kExcludedKinds)
    if (k == known) return k;
  for (const char* known : {kSearchAreaKind, kAreaLimitKind})
    if (k == known) return k;
  return drawn;
}

bool is_exclusion(const PolygonFeature& feature) {
  const std::string kind = kind_of(feature);
  return kind != kSearchAreaKind && kind != kAreaLimitKind;
}

std::string kind_of(const PolygonFeature& feature) {
  const auto& p = feature.properties;
  return p.is_object() && p.contains("kind") && p["kind"].is_string() ? p["kind"].get<std::string>() : std::string();
}

namespace {

std::string kml_coordinates(const Ring& ring) {
  std::string out;
  char buffer[64];
  for (const auto& p : ring) {
    const int n = std::snprintf(buffer, sizeof buffer, "%.7f,%.7f,0 ", p[0], p[1]);
    out.append(buffer, static_cast<std::size_t>(n));
  }
  if (!out.empty()) out.pop_back();
  return out;
}

void kml_ring(pugi::xml_node boundary, const Ring& ring) {
  boundary.append_child("LinearRing").append_child("coordinates").text().set(kml_coordinates(ring).c_str());
}

}  // namespace

std::string kml_of(const std::vector<NamedShape>& shapes, const LocalFrame& frame, const std::string& document_name) {
  pugi::xml_document doc;
  auto declaration = doc.append_child(pugi::node_declaration);
  declaration.append_attribute("version") = "1.0";
  declaration.append_attribute("encoding") = "UTF-8";
  pugi::xml_node kml = doc.append_child("kml");
  kml.append_attribute("xmlns") = "http://www.opengis.net/kml/2.2";
  pugi::xml_node document = kml.append_child("Document");
  document.append_child("name").text().set(document_name.c_str());
  for (const auto& s : shapes) {
    pugi::xml_node placemark = document.append_child("Placemark");
    placemark.append_child("name").text().set(s.name.c_str());
    if (!s.kind.empty()) {
      pugi::xml_node data = placemark.append_child("ExtendedData").append_child("Data");
      data.append_attribute("name") = "kind";
      data.append_child("value").text().set(s.kind.c_str());
    }
    pugi::xml_node parent = s.shape.size() == 1 ? placemark : placemark.append_child("MultiGeometry");
    for (const auto& p : s.shape) {
      pugi::xml_node polygon = parent.append_child("Polygon");
      kml_ring(polygon.append_child("outerBoundaryIs"), lonlat_ring(p.outer(), true, frame));
      for (const auto& hole : p.inners()) kml_ring(polygon.append_child("innerBoundaryIs"), lonlat_ring(hole, false, frame));
    }
  }
  std::ostringstream out;
  doc.save(out, "  ");
  return out.str();
}

nlohmann::json qgc_geofence(const MultiPolygon& no_fly, const LocalFrame& frame) {
  nlohmann::json polygons = nlohmann::json::array();
  for (const auto& p : no_fly) {
    const Ring ring = lonlat_ring(p.outer(), false, frame);  // QGC draws clockwise
    nlohmann::json latlon = nlohmann::json::array();
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) latlon.push_back({ring[i][1], ring[i][0]});  // open, [lat, lon]
    polygons.push_back({{"inclusion", false}, {"polygon", latlon}, {"version", 1}});
  }
  return {{"version", 2}, {"circles", nlohmann::json::array()}, {"polygons", polygons}};
}

}  // namespace sar::geo
