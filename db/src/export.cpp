// Map exports.
#include <sar/db/export.hpp>
#include <sar/geo/error.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <pugixml.hpp>

namespace sar::db {
namespace {

// The ellipse outline as (lat, lon) points, closed, counterclockwise (RFC 7946).
std::vector<geo::Geodetic> ellipse_outline(const Location& l, const geo::LocalFrame& frame, int points = 36) {
  const ErrorEllipse e = l.error_ellipse_95();
  const double az = e.major_azimuth_deg * M_PI / 180.0;
  const Eigen::Vector2d major(std::cos(az), std::sin(az)), minor(-std::sin(az), std::cos(az));
  std::vector<geo::Geodetic> out;
  for (int k = 0; k <= points; ++k) {
    const double t = -2 * M_PI * (k % points) / points;  // from north towards west: counterclockwise
    const Eigen::Vector2d p = Eigen::Vector2d(l.north_m, l.east_m) + std::max(e.semi_major_m, 0.01) * std::cos(t) * major +
                              std::max(e.semi_minor_m, 0.01) * std::sin(t) * minor;
    out.push_back(frame.to_geodetic({p.x(), p.y(), 0.0}));
  }
  return out;
}

// Bodies are found to metres: six decimals of a degree (0.1 m) say all a position knows.
double round6(double deg) { return std::round(deg * 1e6) / 1e6; }

// How a location's T_body was earned: by the colour classifier, or from thermal evidence alone.
const char* evidence(const Location& l) { return l.colour_checked ? "thermal+colour" : "thermal_only"; }

nlohmann::json properties(const Location& l) {
  const ErrorEllipse e = l.error_ellipse_95();
  return {{"id", l.id},
          {"status", to_text(l.status)},
          {"evidence", evidence(l)},
          {"p_body", l.p_body()},
          {"t_frame_s", l.t_frame_s},
          {"t_body_s", l.t_body_s},
          {"observations", l.n_obs},
          {"first_seen_s", l.first_seen_s},
          {"last_seen_s", l.last_seen_s},
          {"ellipse95_semi_major_m", e.semi_major_m},
          {"ellipse95_semi_minor_m", e.semi_minor_m},
          {"ellipse95_major_azimuth_deg", e.major_azimuth_deg}};
}

}  // namespace

std::string to_geojson(const std::vector<Location>& locations, const geo::LocalFrame& frame) {
  nlohmann::json fc = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
  for (const auto& l : locations) {
    fc["features"].push_back({{"type", "Feature"},
                              {"geometry", {{"type", "Point"}, {"coordinates", {round6(l.lon_deg), round6(l.lat_deg)}}}},
                              {"properties", properties(l)}});
    nlohmann::json ring = nlohmann::json::array();
    for (const auto& g : ellipse_outline(l, frame)) ring.push_back({round6(g.lon_deg), round6(g.lat_deg)});
    nlohmann::json p = {{"id", l.id}, {"role", "error_ellipse_95"}};
    fc["features"].push_back({{"type", "Feature"},
                              {"geometry", {{"type", "Polygon"}, {"coordinates", {ring}}}},
                              {"properties", p}});
  }
  return fc.dump(2);
}

std::string to_kml(const std::vector<Location>& locations, const geo::LocalFrame& frame) {
  std::ostringstream k;
  k << std::setprecision(10);
  k << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n"
    << "<name>sar bodies</name>\n";
  for (const auto& l : locations) {
    const ErrorEllipse e = l.error_ellipse_95();
    k << "<Placemark>\n<name>location " << l.id << " (" << to_text(l.status) << (l.colour_checked ? "" : ", thermal only")
      << ")</name>\n<description>p_body "
      << l.p_body() << ", seen " << l.t_frame_s << " s, body " << l.t_body_s << " s, " << l.n_obs
      << " observations, 95% ellipse " << e.semi_major_m << " x " << e.semi_minor_m << " m at "
      << e.major_azimuth_deg << " deg</description>\n<ExtendedData>";
    const nlohmann::json props = properties(l);
    for (const auto& [key, value] : props.items())
      k << "<Data name=\"" << key << "\"><value>" << (value.is_string() ? value.get<std::string>() : value.dump())
        << "</value></Data>";
    k << "</ExtendedData>\n<MultiGeometry>\n<Point><coordinates>" << l.lon_deg << "," << l.lat_deg
      << ",0</coordinates></Point>\n<Polygon><outerBoundaryIs><LinearRing><coordinates>";
    for (const auto& g : ellipse_outline(l, frame)) k << g.lon_deg << "," << g.lat_deg << ",0 ";
    k << "</coordinates></LinearRing></outerBoundaryIs></Polygon>\n</MultiGeometry>\n</Placemark>\n";
  }
  k << "</Document>\n</kml>\n";
  return k.str();
}

namespace {

std::string fixed(double v, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

void lat_lon(pugi::xml_node n, double lat_deg, double lon_deg) {
  n.append_attribute("lat") = fixed(lat_deg, 6).c_str();
  n.append_attribute("lon") = fixed(lon_deg, 6).c_str();
}

std::string iso8601(double utc_s) {
  const std::time_t t = static_cast<std::time_t>(std::floor(utc_s));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[40];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%S", &tm);
  return std::string(buffer) + "." + fixed(utc_s - std::floor(utc_s), 3).substr(2) + "Z";
}

std::string xml_text(const pugi::xml_document& doc) {
  std::ostringstream out;
  doc.save(out, "  ", pugi::format_default, pugi::encoding_utf8);
  return out.str();
}

}  // namespace

std::string to_gpx(const std::vector<Location>& locations, const std::vector<Track>& tracks) {
  pugi::xml_document doc;
  auto declaration = doc.append_child(pugi::node_declaration);
  declaration.append_attribute("version") = "1.0";
  declaration.append_attribute("encoding") = "UTF-8";
  pugi::xml_node gpx = doc.append_child("gpx");
  gpx.append_attribute("version") = "1.1";
  gpx.append_attribute("creator") = "sar";
  gpx.append_attribute("xmlns") = "http://www.topografix.com/GPX/1/1";
  gpx.append_child("metadata").append_child("name").text().set("sar bodies");
  for (const auto& l : locations) {  // GPX 1.1 orders wpt before trk, and a wpt's name before desc
    pugi::xml_node w = gpx.append_child("wpt");
    lat_lon(w, l.lat_deg, l.lon_deg);
    w.append_child("name").text().set(("body " + std::to_string(l.id)).c_str());
    const ErrorEllipse e = l.error_ellipse_95();
    const std::string desc = "p_body " + fixed(l.p_body(), 2) + ", 95 % radius " + fixed(e.semi_major_m, 1) + " m (" +
                             to_text(l.status) + ", " + evidence(l) + ", seen " + fixed(l.t_frame_s, 1) + " s)";
    w.append_child("desc").text().set(desc.c_str());
    const bool confirmed = l.status == LocationStatus::confirmed;  // `db export --all` writes candidates too
    w.append_child("sym").text().set(confirmed ? "Flag, Red" : "Flag, Blue");
    w.append_child("type").text().set(confirmed ? "casualty" : "candidate");
  }
  for (const auto& t : tracks) {
    pugi::xml_node trk = gpx.append_child("trk");
    trk.append_child("name").text().set(t.name.c_str());
    pugi::xml_node seg = trk.append_child("trkseg");
    for (const auto& p : t.points) lat_lon(seg.append_child("trkpt"), p.lat_deg, p.lon_deg);
  }
  return xml_text(doc);
}

std::vector<Track> tracks_of(const nlohmann::json& routes, const std::string& label) {
  std::vector<Track> out;
  if (!routes.is_object() || !routes.contains("features") || !routes["features"].is_array()) return out;
  for (const auto& f : routes["features"]) {
    if (!f.contains("geometry") || !f["geometry"].is_object() || f["geometry"].value("type", "") != "LineString") continue;
    const nlohmann::json p = f.contains("properties") && f["properties"].is_object() ? f["properties"] : nlohmann::json::object();
    std::string name = p.contains("vehicle") && p["vehicle"].is_string() ? p["vehicle"].get<std::string>() : "route";
    name += " " + label;
    if (p.contains("trip") && p["trip"].is_number_integer()) name += " trip " + std::to_string(p["trip"].get<int>());
    // A route is written as one LineString per kind of segment; a ground team follows one line.
    if (out.empty() || out.back().name != name) out.push_back({name, {}});
    for (const auto& c : f["geometry"]["coordinates"]) {
      if (!c.is_array() || c.size() < 2 || !c[0].is_number() || !c[1].is_number()) continue;
      const geo::Geodetic g{c[1].get<double>(), c[0].get<double>(), 0.0};
      auto& points = out.back().points;
      if (points.empty() || points.back().lat_deg != g.lat_deg || points.back().lon_deg != g.lon_deg) points.push_back(g);
    }
  }
  return out;
}

std::string to_cot(const Location& l, const std::string& uid, double time_utc_s) {
  pugi::xml_document doc;
  auto declaration = doc.append_child(pugi::node_declaration);
  declaration.append_attribute("version") = "1.0";
  declaration.append_attribute("encoding") = "UTF-8";
  declaration.append_attribute("standalone") = "yes";
  pugi::xml_node event = doc.append_child("event");
  const std::string now = iso8601(time_utc_s);
  event.append_attribute("version") = "2.0";
  event.append_attribute("uid") = uid.c_str();
  // A confirmed body is a casualty (ATAK's CASEVAC marker); a candidate only something unknown on the ground.
  event.append_attribute("type") = l.status == LocationStatus::confirmed ? "b-r-f-h-c" : "a-u-G";
  event.append_attribute("how") = "m-i";         // machine-derived: a position mensurated from imagery
  event.append_attribute("time") = now.c_str();
  event.append_attribute("start") = now.c_str();
  event.append_attribute("stale") = iso8601(time_utc_s + 3600).c_str();
  pugi::xml_node point = event.append_child("point");
  lat_lon(point, l.lat_deg, l.lon_deg);
  point.append_attribute("hae") = "9999999.0";  // unknown height: CoT's convention
  // The 95 % ellipse needs two observations; with fewer the error is unknown, not zero.
  point.append_attribute("ce") = l.n_obs >= 2 ? fixed(l.error_ellipse_95().semi_major_m, 1).c_str() : "9999999.0";
  point.append_attribute("le") = "9999999.0";
  pugi::xml_node detail = event.append_child("detail");
  detail.append_child("contact").append_attribute("callsign") = ("body " + std::to_string(l.id)).c_str();
  detail.append_child("remarks").text().set(("p_body " + fixed(l.p_body(), 2) + ", seen " + fixed(l.t_frame_s, 1) +
                                             " s, " + evidence(l)).c_str());
  return xml_text(doc);
}

std::string to_csv(const std::vector<Location>& locations) {
  std::ostringstream c;
  c << std::setprecision(10);
  c << "id,status,evidence,lat_deg,lon_deg,north_m,east_m,p_body,t_frame_s,t_body_s,observations,first_seen_s,"
       "last_seen_s,ellipse95_semi_major_m,ellipse95_semi_minor_m,ellipse95_major_azimuth_deg\n";
  for (const auto& l : locations) {
    const ErrorEllipse e = l.error_ellipse_95();
    c << l.id << "," << to_text(l.status) << "," << evidence(l) << "," << l.lat_deg << "," << l.lon_deg << "," << l.north_m << "," << l.east_m << ","
      << l.p_body() << "," << l.t_frame_s << "," << l.t_body_s << "," << l.n_obs << "," << l.first_seen_s << ","
      << l.last_seen_s << "," << e.semi_major_m << "," << e.semi_minor_m << "," << e.major_azimuth_deg << "\n";
  }
  return c.str();
}

void write_text(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw InputError(file.string() + ": cannot write");
  out << text;
  out.close();  // a full disk shows at the flush, not before
  if (!out) throw InputError(file.string() + ": write failed (disk full?)");
}

}  // namespace sar::db
