// The files operators draw polygons in, read by their content: GeoJSON (CalTopo/SARTopo, QGIS),
// KML (Google Earth) and QGroundControl's .plan. Each becomes one GeoJSON FeatureCollection so
// that every reader of polygons checks them by the same rules (geo/geojson.hpp).
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sar/geo/geojson.hpp"
#include "sar/geo/polygon.hpp"

namespace sar::geo {

/// So many vertices no operator draws in one ring (GeoJSON, KML or a .plan): a ring beyond it is
/// an attack on the geometry checks, refused by every reader.
inline constexpr std::size_t kMaxRingVertices = 200'000;

/// The kinds a .plan gives its polygons (properties.kind); KML and GeoJSON name theirs.
inline constexpr const char* kSearchAreaKind = "search_area";  ///< a survey's polygon
inline constexpr const char* kAreaLimitKind = "area_limit";    ///< a geofence inclusion zone
inline constexpr const char* kNoFlyKind = "no_fly";            ///< a geofence exclusion zone
/// The kinds of excluded regions (candidates in them are dropped; no_fly is kept out of routes).
inline constexpr const char* kExcludedKinds[] = {"water", "building", "road", "no_fly", "custom"};

/// A kind as drawn ("Water", " no-fly ", "No Fly") as the project spells it ("water", "no_fly")
/// when it is one of the kinds above or the .plan ones; any other text (an operator's own kind,
/// "sector B") as it is.
[[nodiscard]] std::string canonical_kind(const std::string& drawn);

/// The polygons of a GeoJSON, KML or .plan text as a GeoJSON FeatureCollection ([lon, lat], rings
/// closed), told apart by content: XML whose root is <kml>, JSON with "fileType": "Plan", other
/// JSON as GeoJSON. KML: every Placemark's Polygons (MultiGeometry included, inner boundaries as holes),
/// properties.name from <name>, properties.kind from ExtendedData "kind" or else from a kind
/// named in the name. A .plan: each survey polygon (kind search_area) and each geofence polygon
/// and circle (area_limit when inclusion, no_fly when exclusion). Errors name `source`, the
/// element or key path and the reason; GeoJSON is returned as parsed, for parse_polygon_features.
[[nodiscard]] nlohmann::json polygons_as_geojson(const std::string& text, const std::string& source);

/// A search area as an operator's file states it: the union of its area polygons, cut to its
/// area limits when it has any; beside it the features of an excluded region's kind (water,
/// building, road, custom, no_fly), which one file drawn in Google Earth often holds too.
struct SearchAreaPolygons {
  MultiPolygon area;
  MultiPolygon no_fly;                    ///< the excluded features of kind no_fly
  std::vector<PolygonFeature> excluded;  ///< every feature of an excluded region's kind
};

/// Splits features by kind: area_limit into the limits, an excluded region's kind into excluded
/// (and no_fly), any other (none, search_area, a kind of the operator's own) into the area. sar::InputError naming `source`
/// when no area remains.
[[nodiscard]] SearchAreaPolygons search_area_of(const std::vector<PolygonFeature>& features, const std::string& source);

/// Whether a feature read for excluded regions is one: a .plan's survey polygon and inclusion
/// zones are where to fly, not where not to.
[[nodiscard]] bool is_exclusion(const PolygonFeature& feature);

/// A named set of polygons to write.
struct NamedShape {
  std::string name;
  std::string kind;  ///< properties.kind / ExtendedData "kind"; may be empty
  MultiPolygon shape;
};

/// A KML document (Google Earth) of one Placemark per shape: a Polygon, or a MultiGeometry of
/// them, with inner boundaries for holes and the kind in ExtendedData. Reads back with
/// polygons_as_geojson to the same polygons (to 1 cm).
[[nodiscard]] std::string kml_of(const std::vector<NamedShape>& shapes, const LocalFrame& frame,
                                 const std::string& document_name);

/// A QGroundControl plan's "geoFence": each no-fly zone's outer ring an exclusion polygon (QGC
/// fences have no holes: the outer ring is the conservative fence). Reads back with
/// polygons_as_geojson as no_fly features.
[[nodiscard]] nlohmann::json qgc_geofence(const MultiPolygon& no_fly, const LocalFrame& frame);

/// properties.kind when it is a string, else "".
[[nodiscard]] std::string kind_of(const PolygonFeature& feature);

}  // namespace sar::geo
