// A real elevation model under the detector and the simulator: a GeoTIFF DEM or DSM (any raster
// GDAL reads, in any projected or geographic CRS) resampled onto the local NED terrain grid.
#pragma once

#include <sar/geo/geodesy.hpp>
#include <sar/geo/ground.hpp>

#include <filesystem>
#include <optional>
#include <string>

namespace sar::geo {

/// What the heights of a file are measured from.
struct VerticalDatum {
  enum class Kind {
    ellipsoid,    ///< metres above the WGS84 ellipsoid (what sar uses everywhere)
    orthometric,  ///< metres above the geoid (mean sea level): ellipsoid height = height + geoid_offset_m
  };
  Kind kind = Kind::ellipsoid;
  double geoid_offset_m = 0.0;  ///< the geoid's height above the ellipsoid here (N), for orthometric

  /// The ellipsoid height of a height given in this datum.
  [[nodiscard]] double to_ellipsoid_m(double height_m) const {
    return kind == Kind::orthometric ? height_m + geoid_offset_m : height_m;
  }
};

/// Parses "ellipsoid" or "orthometric"; sar::InputError naming `what` otherwise.
[[nodiscard]] VerticalDatum::Kind vertical_datum_kind(const std::string& name, const std::string& what);

/// Reads band 1 of a georeferenced raster and resamples it onto a north/east grid in `frame`
/// (posts every `spacing_m`, default the raster's own pixel size), covering the raster's extent.
/// Each post: its geodetic position, then the raster's CRS, then bilinear between pixel centres;
/// no-data (or NaN) pixels make holes. Heights become "up" in the local frame, through the datum.
/// sar::InputError names the file: unreadable, not georeferenced, no CRS, no valid height, or
/// more than `max_posts` posts.
[[nodiscard]] TerrainGrid load_dem(const std::filesystem::path& file, const LocalFrame& frame,
                                   const VerticalDatum& datum, std::optional<double> spacing_m = std::nullopt,
                                   long max_posts = 25'000'000);

/// Writes a terrain grid as a single-band Float32 GeoTIFF in WGS84 / UTM of the frame's origin,
/// heights above the ellipsoid (for the simulator's worlds and tests; load_dem reads it back).
void save_dem_geotiff(const std::filesystem::path& file, const TerrainGrid& terrain, const LocalFrame& frame);

}  // namespace sar::geo
