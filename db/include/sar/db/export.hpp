// Files the operators' tools read: GeoJSON, KML, GPX, CSV and Cursor on Target of the map's bodies (or every location),
// each with certainty p_body, observation time and count, and the 95 % error ellipse.
#pragma once

#include <sar/db/database.hpp>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sar::db {

/// GeoJSON FeatureCollection: per location a Point with its properties and, as a second feature,
/// the error ellipse as a Polygon (property "role": "error_ellipse_95").
[[nodiscard]] std::string to_geojson(const std::vector<Location>& locations, const geo::LocalFrame& frame);
/// KML document: per location a Placemark with the point and the ellipse.
[[nodiscard]] std::string to_kml(const std::vector<Location>& locations, const geo::LocalFrame& frame);
/// A line a ground team can follow: a planned route or a flown track, as (lat, lon) points.
struct Track {
  std::string name;
  std::vector<geo::Geodetic> points;
};

/// GPX 1.1 for a handheld GPS: per location a waypoint named "body ID" whose description gives
/// p_body and the 95 % radius, and each track as a <trk>.
[[nodiscard]] std::string to_gpx(const std::vector<Location>& locations, const std::vector<Track>& tracks);

/// Tracks from a GeoJSON FeatureCollection of routes (planning's scan or delivery routes): one
/// per vehicle and trip, named "<vehicle> <label>[ trip N]".
[[nodiscard]] std::vector<Track> tracks_of(const nlohmann::json& routes_geojson, const std::string& label);

/// One Cursor on Target event (TAK) for a confirmed body: type b-r-f-h-c (casualty), ce the 95 %
/// ellipse's semi-major axis (unknown, 9999999, under two observations), `time_utc_s` its time
/// (Unix seconds) and stale an hour later. A candidate (`db export --all`) is type a-u-G.
[[nodiscard]] std::string to_cot(const Location& location, const std::string& uid, double time_utc_s);

/// CSV with a header line.
[[nodiscard]] std::string to_csv(const std::vector<Location>& locations);

/// Writes text to a file; sar::InputError naming it when that fails.
void write_text(const std::filesystem::path& file, const std::string& text);

}  // namespace sar::db
