// Reading polygons from GeoJSON (and writing them) (RFC 7946: [lon, lat] positions, WGS84) into the local frame.
// Shared by the database's excluded regions and the planner's search areas and no-fly zones, so
// that every polygon an operator draws is checked by the same rules with the same messages.
#pragma once

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sar/geo/geodesy.hpp"
#include "sar/geo/polygon.hpp"

namespace sar::geo {

/// One Polygon or MultiPolygon feature.
struct PolygonFeature {
  MultiPolygon shape;         ///< local frame, metres (x = east_m, y = north_m), valid
  nlohmann::json properties;  ///< the feature's properties (an object, possibly empty)
  nlohmann::json geometry;    ///< the geometry as read, for storing it unchanged
  std::string where;          ///< how messages name it: "FILE: feature K"
};

/// The feature as a message names it: where it was read, and its properties.name when it has one.
[[nodiscard]] std::string describe(const PolygonFeature& feature);

/// The first of `features` whose shape holds the point (local metres), or none.
[[nodiscard]] const PolygonFeature* feature_holding(const std::vector<PolygonFeature>& features,
                                                    const PointEN& point);

/// Parses a FeatureCollection, a single Feature or a bare Polygon/MultiPolygon geometry. Every
/// feature is checked before any is returned: an unclosed ring, fewer than 3 distinct points,
/// self-intersection, NaN or out-of-range coordinates throw sar::InputError naming `source`, the
/// feature index and the reason.
[[nodiscard]] std::vector<PolygonFeature> parse_polygon_features(const std::string& text,
                                                                 const std::string& source,
                                                                 const LocalFrame& frame);

/// Reads and parses a file (sar::InputError naming the file when it cannot be read).
[[nodiscard]] std::vector<PolygonFeature> read_polygon_features(const std::filesystem::path& file,
                                                                const LocalFrame& frame);

/// The first position of the first polygon of a GeoJSON text, as a geodetic point at `alt_m`:
/// a natural local origin for a file whose frame is not given otherwise.
[[nodiscard]] Geodetic first_position(const std::string& text, const std::string& source, double alt_m);

/// A body of ground truth: a Point feature with properties id and kind.
struct PointFeature {
  std::string id;    ///< properties.id, required, unique in the file
  std::string kind;  ///< properties.kind: "person" (when not given) or "dummy"
  double lat_deg = 0.0;
  double lon_deg = 0.0;
};

/// Reads a FeatureCollection of Point features. sar::InputError names the file, the feature and
/// the reason: not a point, a position outside [-90, 90] x [-180, 180] (a body the map cannot
/// hold would drop out of a count unseen, or match after a wrap), no id or one given twice, a
/// kind other than person or dummy.
[[nodiscard]] std::vector<PointFeature> read_point_features(const std::filesystem::path& file);

/// A local polygon set as a GeoJSON geometry (Polygon for one, else MultiPolygon) as RFC 7946 has
/// it: [lon, lat] on WGS84, exterior rings counterclockwise, holes clockwise, 7 decimals (1 cm).
[[nodiscard]] nlohmann::json polygon_geometry(const MultiPolygon& shape, const LocalFrame& frame);

/// A ring as closed [lon, lat] positions at 7 decimals, counterclockwise or clockwise as asked.
[[nodiscard]] std::vector<std::array<double, 2>> lonlat_ring(const Polygon::ring_type& ring, bool counterclockwise,
                                                             const LocalFrame& frame);

/// Rounds degrees to 7 decimals (about 1 cm), the precision of every GeoJSON position written.
[[nodiscard]] double round_deg(double deg);

/// Reads a whole text file (sar::InputError naming the file when it cannot be read).
[[nodiscard]] std::string read_text_file(const std::filesystem::path& file);

}  // namespace sar::geo
