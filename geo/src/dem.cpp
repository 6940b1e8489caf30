// GeoTIFF elevation models through GDAL: the raster's CRS to WGS84 and the local frame.
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>

#include <cpl_conv.h>
#include <gdal.h>
#include <ogr_srs_api.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

namespace sar::geo {
namespace {

void register_gdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);  // errors come back as values and our messages
  });
}

std::string last_gdal_error() {
  const char* m = CPLGetLastErrorMsg();
  return m && *m ? m : "unknown GDAL error";
}

struct DatasetCloser {
  void operator()(void* d) const { GDALClose(static_cast<GDALDatasetH>(d)); }
};
using Dataset = std::unique_ptr<void, DatasetCloser>;
struct SrsDeleter {
  void operator()(void* s) const { OSRDestroySpatialReference(static_cast<OGRSpatialReferenceH>(s)); }
};
using Srs = std::unique_ptr<void, SrsDeleter>;
struct TransformDeleter {
  void operator()(void* t) const { OCTDestroyCoordinateTransformation(static_cast<OGRCoordinateTransformationH>(t)); }
};
using Transform = std::unique_ptr<void, TransformDeleter>;

Srs wgs84() {
  Srs s(OSRNewSpatialReference(nullptr));
  OSRImportFromEPSG(static_cast<OGRSpatialReferenceH>(s.get()), 4326);
  // Longitude first, as every GIS file and our code order it.
  OSRSetAxisMappingStrategy(static_cast<OGRSpatialReferenceH>(s.get()), OAMS_TRADITIONAL_GIS_ORDER);
  return s;
}

// A transverse Mercator centred on the frame's origin: its metres are the local east and north to
// micrometres over kilometres (both are the tangent plane to second order).
Srs local_tmerc(const LocalFrame& frame) {
  Srs s(OSRNewSpatialReference(nullptr));
  const auto h = static_cast<OGRSpatialReferenceH>(s.get());
  OSRSetWellKnownGeogCS(h, "WGS84");
  OSRSetTM(h, frame.origin().lat_deg, frame.origin().lon_deg, 1.0, 0.0, 0.0);
  OSRSetAxisMappingStrategy(h, OAMS_TRADITIONAL_GIS_ORDER);
  return s;
}

}  // namespace

VerticalDatum::Kind vertical_datum_kind(const std::string& name, const std::string& what) {
  if (name == "ellipsoid") return VerticalDatum::Kind::ellipsoid;
  if (name == "orthometric") return VerticalDatum::Kind::orthometric;
  throw InputError(what + ": '" + name + "' is not one of ellipsoid, orthometric");
}

TerrainGrid load_dem(const std::filesystem::path& file, const LocalFrame& frame, const VerticalDatum& datum,
                     std::optional<double> spacing_m, long max_posts) {
  register_gdal();
  const std::string name = file.string();
  require_regular_file(file);
  if (!std::isfinite(datum.geoid_offset_m) || std::abs(datum.geoid_offset_m) > 200)
    throw InputError(name + ": geoid offset " + format_number(datum.geoid_offset_m) +
                     " m is outside [-200, 200]");
  Dataset ds(GDALOpen(name.c_str(), GA_ReadOnly));
  if (!ds) throw InputError(name + ": not a raster GDAL can read (" + last_gdal_error() + ")");
  const auto dh = static_cast<GDALDatasetH>(ds.get());
  const int width = GDALGetRasterXSize(dh), height = GDALGetRasterYSize(dh);
  // Heights are one band, with at most an alpha band beside it (gdalwarp -dstalpha); three are an
  // orthophoto or a hillshade given in its place.
  const int bands = GDALGetRasterCount(dh);
  const bool with_alpha =
      bands == 2 && GDALGetRasterColorInterpretation(GDALGetRasterBand(dh, 2)) == GCI_AlphaBand;
  if ((bands != 1 && !with_alpha) || width < 2 || height < 2)
    throw InputError(
        name + ": needs one band of heights (and at most an alpha band) of at least 2 x 2 pixels (has " +
        std::to_string(bands) + " of " + std::to_string(width) + " x " + std::to_string(height) + ")");
  double gt[6];
  if (GDALGetGeoTransform(dh, gt) != CE_None) throw InputError(name + ": not georeferenced (no geotransform)");
  if (gt[2] != 0.0 || gt[4] != 0.0) throw InputError(name + ": rotated rasters are not supported");
  if (!(gt[1] != 0.0 && gt[5] != 0.0) || !std::isfinite(gt[1]) || !std::isfinite(gt[5]))
    throw InputError(name + ": pixel size is zero or not finite");
  const char* wkt = GDALGetProjectionRef(dh);
  if (!wkt || !*wkt) throw InputError(name + ": no coordinate reference system");
  Srs raster_srs(OSRNewSpatialReference(wkt));
  if (!raster_srs) throw InputError(name + ": coordinate reference system not understood");
  OSRSetAxisMappingStrategy(static_cast<OGRSpatialReferenceH>(raster_srs.get()), OAMS_TRADITIONAL_GIS_ORDER);
  const Srs geographic = wgs84();
  Transform to_raster(OCTNewCoordinateTransformation(static_cast<OGRSpatialReferenceH>(geographic.get()),
                                                     static_cast<OGRSpatialReferenceH>(raster_srs.get())));
  Transform to_geographic(OCTNewCoordinateTransformation(static_cast<OGRSpatialReferenceH>(raster_srs.get()),
                                                         static_cast<OGRSpatialReferenceH>(geographic.get())));
  if (!to_raster || !to_geographic) throw InputError(name + ": no transformation to WGS84 (" + last_gdal_error() + ")");

  // Band 1, as doubles; no-data becomes NaN.
  const GDALRasterBandH band = GDALGetRasterBand(dh, 1);
  if (static_cast<long>(width) * height > max_posts)
    throw InputError(name + ": " + std::to_string(width) + " x " + std::to_string(height) + " pixels exceed " +
                     std::to_string(max_posts));
  std::vector<double> raster(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  if (GDALRasterIO(band, GF_Read, 0, 0, width, height, raster.data(), width, height, GDT_Float64, 0, 0) != CE_None)
    throw InputError(name + ": cannot read band 1 (" + last_gdal_error() + ")");
  std::vector<double> alpha;
  if (with_alpha) {
    alpha.resize(raster.size());
    if (GDALRasterIO(GDALGetRasterBand(dh, 2), GF_Read, 0, 0, width, height, alpha.data(), width, height,
                     GDT_Float64, 0, 0) != CE_None)
      throw InputError(name + ": cannot read its alpha band (" + last_gdal_error() + ")");
  }
  int has_nodata = 0;
  const double nodata = GDALGetRasterNoDataValue(band, &has_nodata);
  // Heights stored as integers carry a scale and offset (height = offset + scale * stored): the
  // stored numbers alone put the ground 100 m or 1300 m off. No-data is a stored value.
  int has_scale = 0, has_offset = 0;
  const double scale = GDALGetRasterScale(band, &has_scale), offset = GDALGetRasterOffset(band, &has_offset);
  const double k = has_scale ? scale : 1.0, b = has_offset ? offset : 0.0;
  if (!std::isfinite(k) || k == 0.0 || !std::isfinite(b))
    throw InputError(name + ": band 1's scale " + format_number(k) + " or offset " + format_number(b) +
                     " is not a usable height conversion");
  long valid = 0;
  for (std::size_t i = 0; i < raster.size(); ++i) {
    double& v = raster[i];
    if ((has_nodata && v == nodata) || (with_alpha && alpha[i] == 0)) v = std::nan("");  // transparent: none
    v = b + k * v;
    if (!std::isfinite(v) || std::abs(v) > 20'000) v = std::nan("");
    valid += std::isfinite(v) ? 1 : 0;
  }
  if (valid == 0)
    throw InputError(name + ": no pixel holds a height within +/-20000 m (all no-data or out of range)");

  // The extent of the raster's pixel centres in local metres: its border, sampled, through WGS84.
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  const int samples = 16;
  for (int i = 0; i <= samples; ++i) {
    for (int edge = 0; edge < 4; ++edge) {
      const double f = static_cast<double>(i) / samples;
      const double right = width - 0.5, bottom = height - 0.5;
      const double px = edge == 0 ? 0.5 + f * (width - 1) : edge == 1 ? right : edge == 2 ? right - f * (width - 1) : 0.5;
      const double py = edge == 0 ? 0.5 : edge == 1 ? 0.5 + f * (height - 1) : edge == 2 ? bottom : bottom - f * (height - 1);
      double x = gt[0] + px * gt[1], y = gt[3] + py * gt[5], z = 0;
      if (!OCTTransform(static_cast<OGRCoordinateTransformationH>(to_geographic.get()), 1, &x, &y, &z))
        throw InputError(name + ": its corners do not transform to WGS84");
      const Eigen::Vector3d ned = frame.to_ned({y, x, frame.origin().alt_m});
      lo = lo.cwiseMin(ned.head<2>());
      hi = hi.cwiseMax(ned.head<2>());
    }
  }
  // A DEM of another place is a wrong file, not a grid of millions of empty posts.
  constexpr double kMaxReach_m = 100'000.0;
  const Eigen::Vector2d gap = lo.cwiseMax(-hi).cwiseMax(Eigen::Vector2d::Zero());  // origin to the extent
  if (!(lo.allFinite() && hi.allFinite()) || gap.norm() > kMaxReach_m)
    throw InputError(name + ": it lies " + format_number(gap.norm() / 1000) +
                     " km from the mission's origin: is it the elevation model of this place?");
  // Posts at the raster's own ground resolution unless asked otherwise (metres, or degrees to metres).
  double native_m = std::min(std::abs(gt[1]), std::abs(gt[5]));
  if (OSRIsGeographic(static_cast<OGRSpatialReferenceH>(raster_srs.get()))) native_m *= 111'000.0;
  const double step = spacing_m.value_or(native_m);
  if (!(step > 0.0) || !std::isfinite(step)) throw InputError(name + ": post spacing must be positive");
  const double rows_d = std::floor((hi.x() - lo.x()) / step) + 1, cols_d = std::floor((hi.y() - lo.y()) / step) + 1;
  if (!(rows_d >= 2 && cols_d >= 2)) throw InputError(name + ": covers less than two posts");
  if (rows_d * cols_d > static_cast<double>(max_posts))
    throw InputError(name + ": " + std::to_string(static_cast<long>(rows_d)) + " x " +
                     std::to_string(static_cast<long>(cols_d)) + " posts at " + std::to_string(step) +
                     " m exceed " + std::to_string(max_posts));
  const int rows = static_cast<int>(rows_d), cols = static_cast<int>(cols_d);

  // Each post: local -> WGS84 -> raster pixel -> bilinear height -> the local up of that ground point.
  std::vector<double> x(static_cast<std::size_t>(rows) * cols), y(x.size()), z(x.size(), 0.0);
  std::vector<Geodetic> posts(x.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t k = static_cast<std::size_t>(r) * cols + c;
      posts[k] = frame.to_geodetic({lo.x() + r * step, lo.y() + c * step, 0.0});
      x[k] = posts[k].lon_deg;
      y[k] = posts[k].lat_deg;
    }
  std::vector<int> ok(x.size(), 0);
  OCTTransformEx(static_cast<OGRCoordinateTransformationH>(to_raster.get()), static_cast<int>(x.size()), x.data(),
                 y.data(), z.data(), ok.data());
  auto pixel = [&](int i, int j) { return raster[static_cast<std::size_t>(j) * width + i]; };
  std::vector<double> up(x.size(), std::nan(""));
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!ok[k]) continue;
    // Pixel centres sit at +0.5 (GDAL's geotransform gives pixel corners).
    // A post on the outermost centres may come back a rounding error outside them.
    constexpr double kEdge_px = 1e-6;
    double u = (x[k] - gt[0]) / gt[1] - 0.5, v = (y[k] - gt[3]) / gt[5] - 0.5;
    if (!(u >= -kEdge_px && v >= -kEdge_px && u <= width - 1 + kEdge_px && v <= height - 1 + kEdge_px)) continue;
    u = std::clamp(u, 0.0, width - 1.0);
    v = std::clamp(v, 0.0, height - 1.0);
    const int i = std::clamp(static_cast<int>(u), 0, width - 2), j = std::clamp(static_cast<int>(v), 0, height - 2);
    const double fu = u - i, fv = v - j;
    const double h = (1 - fv) * ((1 - fu) * pixel(i, j) + fu * pixel(i + 1, j)) +
                     fv * ((1 - fu) * pixel(i, j + 1) + fu * pixel(i + 1, j + 1));
    if (!std::isfinite(h)) continue;  // next to a no-data pixel
    Geodetic g = posts[k];
    g.alt_m = datum.to_ellipsoid_m(h);
    up[k] = -frame.to_ned(g).z();
  }
  try {
    return TerrainGrid(lo, step, rows, cols, std::move(up), TerrainGrid::Holes::allowed);
  } catch (const InputError& e) {
    throw InputError(name + ": " + e.what());
  }
}

void save_dem_geotiff(const std::filesystem::path& file, const TerrainGrid& terrain, const LocalFrame& frame) {
  register_gdal();
  GDALDriverH driver = GDALGetDriverByName("GTiff");
  if (!driver) throw RuntimeFault("GDAL has no GTiff driver");
  const int rows = terrain.rows(), cols = terrain.cols();
  const char* options[] = {"COMPRESS=DEFLATE", nullptr};
  Dataset ds(GDALCreate(driver, file.string().c_str(), cols, rows, 1, GDT_Float32, const_cast<char**>(options)));
  if (!ds) throw InputError(file.string() + ": cannot create (" + last_gdal_error() + ")");
  const auto dh = static_cast<GDALDatasetH>(ds.get());
  // North up: raster row 0 is the northern row of posts; pixel centres on the posts.
  const double s = terrain.spacing_m();
  const Eigen::Vector2d sw = terrain.south_west_corner_m(), ne = terrain.north_east_corner_m();
  double gt[6] = {sw.y() - 0.5 * s, s, 0.0, ne.x() + 0.5 * s, 0.0, -s};
  GDALSetGeoTransform(dh, gt);
  const Srs tm = local_tmerc(frame);
  char* wkt = nullptr;
  OSRExportToWkt(static_cast<OGRSpatialReferenceH>(tm.get()), &wkt);
  GDALSetProjection(dh, wkt);
  CPLFree(wkt);
  std::vector<float> heights(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double n = ne.x() - r * s, e = sw.y() + c * s;
      const double up = terrain.height_up_m(n, e);
      heights[static_cast<std::size_t>(r) * cols + c] =
          std::isfinite(up) ? static_cast<float>(frame.to_geodetic({n, e, -up}).alt_m) : NAN;
    }
  const GDALRasterBandH band = GDALGetRasterBand(dh, 1);
  GDALSetRasterNoDataValue(band, NAN);
  if (GDALRasterIO(band, GF_Write, 0, 0, cols, rows, heights.data(), cols, rows, GDT_Float32, 0, 0) != CE_None)
    throw InputError(file.string() + ": cannot write (" + last_gdal_error() + ")");
}

}  // namespace sar::geo
