// Map exports.
#include <sar/db/export.hpp>
#include <sar/geo/error.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace sar::db {
namespace {

// The ellipse outline as (lat, lon) points, closed.
std::vector<geo::Geodetic> ellipse_outline(const Location& l, const geo::LocalFrame& frame, int points = 36) {
  const ErrorEllipse e = l.error_ellipse_95();
  const double az = e.major_azimuth_deg * M_PI / 180.0;
  const Eigen::Vector2d major(std::cos(az), std::sin(az)), minor(-std::sin(az), std::cos(az));
  std::vector<geo::Geodetic> out;
  for (int k = 0; k <= points; ++k) {
    const double t = 2 * M_PI * (k % points) / points;
    const Eigen::Vector2d p = Eigen::Vector2d(l.north_m, l.east_m) + std::max(e.semi_major_m, 0.01) * std::cos(t) * major +
                              std::max(e.semi_minor_m, 0.01) * std::sin(t) * minor;
    out.push_back(frame.to_geodetic({p.x(), p.y(), 0.0}));
  }
  return out;
}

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
                              {"geometry", {{"type", "Point"}, {"coordinates", {l.lon_deg, l.lat_deg}}}},
                              {"properties", properties(l)}});
    nlohmann::json ring = nlohmann::json::array();
    for (const auto& g : ellipse_outline(l, frame)) ring.push_back({g.lon_deg, g.lat_deg});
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
  if (!out) throw InputError(file.string() + ": write failed");
}

}  // namespace sar::db
