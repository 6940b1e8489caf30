// The pictures a run leaves in its output folder for the people who read it: the map (the
// paper's Fig. 8: search area, excluded and covered ground, routes or tracks, bodies with their
// 95 % ellipses, the truth when there is one) and the scatter of geolocation errors (Fig. 6).
#pragma once

#include <sar/db/database.hpp>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace sar::report {

struct MapPoint {
  std::string id;
  double north_m = 0, east_m = 0;
};

/// What the map marks besides what it reads from the folder.
struct MapMarks {
  bool has_truth = false;
  std::vector<MapPoint> truth;            ///< true bodies (green circles)
  std::vector<db::Location> confirmed;    ///< confirmed bodies, each with its 95 % ellipse
  std::vector<int> confirmed_truth;       ///< per confirmed: the truth it matched, or one of:
  static constexpr int kFalsePositive = -1;
  static constexpr int kNotSearched = -2;  ///< a body's outside the area or in an excluded region: neither
  std::vector<int> missed_truth;          ///< truths no confirmed body matched (red rings)
  std::vector<MapPoint> not_searched;     ///< true bodies outside the area or excluded (grey circles)
};

/// Writes outdir/map.png and map.svg from outdir/{search-area, excluded, scan-routes,
/// track}.geojson (what is there) and the marks: a scale bar, a north arrow, a metric grid from
/// the origin, a legend naming each vehicle's colour, each confirmed body with its id, p_body and
/// 95 % ellipse. outdir/map.json, when present, gives the "title" and a "basemap": an orthophoto
/// GeoTIFF drawn underneath.
void draw_map(const std::filesystem::path& outdir, const db::Database& map, const MapMarks& marks);

/// sar::InputError naming `file` unless it is a georeferenced raster a map can draw underneath.
void check_basemap(const std::filesystem::path& file);

/// Writes outdir/errors.png: each (north, east) error in metres on labelled axes, with 1-5 m
/// rings, their mean and the 95 % ellipse of their scatter.
void draw_errors(const std::filesystem::path& outdir, const std::vector<std::pair<double, double>>& errors_ne_m);

/// The marks of a map without truth: its confirmed locations.
[[nodiscard]] MapMarks confirmed_only(const db::Database& map);

}  // namespace sar::report
