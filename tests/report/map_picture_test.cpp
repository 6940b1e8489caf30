// The map a search manager prints: drawn with Cairo as PNG and SVG, an orthophoto underneath in
// its own projection, a legend and labels; and the errors' picture with their mean and ellipse.
#include <sar/db/database.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/error.hpp>
#include <sar/report/map_picture.hpp>

#include "test_data.hpp"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>
#include <opencv2/imgcodecs.hpp>
#include <pugixml.hpp>

#include <cmath>
#include <fstream>

namespace sar::report {
namespace {

namespace fs = std::filesystem;
const geo::Geodetic kOrigin{55.703, 13.405, 60.0};

// A red orthophoto in UTM 33N (EPSG:32633) over the whole area and more: a map that draws it
// must reproject it from metres east and north of the zone to the local frame.
void write_red_orthophoto(const fs::path& file, const geo::LocalFrame& frame) {
  GDALAllRegister();
  const geo::UtmPoint sw = geo::to_utm(frame.to_geodetic({-200, -200, 0}));
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  GDALDataset* ds = gtiff->Create(file.c_str(), 200, 200, 3, GDT_Byte, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {sw.easting_m, 3.0, 0, sw.northing_m + 600.0, 0, -3.0};  // 600 m square, 3 m pixels
  ds->SetGeoTransform(gt);
  OGRSpatialReference utm;
  utm.importFromEPSG(32600 + sw.zone);
  ds->SetSpatialRef(&utm);
  std::vector<std::uint8_t> band(200 * 200);
  for (int b = 1; b <= 3; ++b) {
    std::fill(band.begin(), band.end(), b == 1 ? 220 : 20);
    ASSERT_EQ(ds->GetRasterBand(b)->RasterIO(GF_Write, 0, 0, 200, 200, band.data(), 200, 200, GDT_Byte, 0, 0), CE_None);
  }
  GDALClose(ds);
}

struct Folder {
  fs::path dir;
  db::Database map;
  explicit Folder(const std::string& name)
      : dir(sar::test::scratch_dir(name)), map(db::Database::open(dir / "merged.sqlite", kOrigin)) {
    const geo::LocalFrame& frame = map.frame();
    auto lonlat = [&](double n, double e) {
      const geo::Geodetic g = frame.to_geodetic({n, e, 0});
      return nlohmann::json::array({g.lon_deg, g.lat_deg});
    };
    std::ofstream(dir / "search-area.geojson")
        << nlohmann::json{{"type", "Polygon"},
                          {"coordinates", {{lonlat(0, 0), lonlat(0, 120), lonlat(100, 120), lonlat(100, 0), lonlat(0, 0)}}}}
               .dump();
    nlohmann::json routes = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
    for (const char* v : {"uav1", "uav2"})
      routes["features"].push_back({{"type", "Feature"},
                                    {"properties", {{"vehicle", v}, {"kind", "sweep"}}},
                                    {"geometry", {{"type", "LineString"}, {"coordinates", {lonlat(10, 10), lonlat(90, 110)}}}}});
    std::ofstream(dir / "scan-routes.geojson") << routes.dump();
    for (const auto& [n, e] : {std::pair{30.0, 40.0}, std::pair{70.0, 90.0}}) {
      db::Location l;
      l.north_m = n;
      l.east_m = e;
      l.t_frame_s = 6;
      l.t_body_s = 5;
      l.status = db::LocationStatus::confirmed;
      for (double d : {0.0, 0.6, -0.4, 0.2}) l.add_observation(n + d, e - 0.5 * d);
      map.insert_location(l);
    }
  }
};

int red_pixels(const cv::Mat& img) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      n += p[2] > 180 && p[1] < 80 && p[0] < 80;
    }
  return n;
}

TEST(MapPicture, PngAndSvgWithLegendAndAnOrthophotoInItsOwnProjection) {
  Folder plain("map-plain");
  draw_map(plain.dir, plain.map, confirmed_only(plain.map));
  const cv::Mat without = cv::imread((plain.dir / "map.png").string());
  ASSERT_FALSE(without.empty());
  EXPECT_EQ(red_pixels(without), 0);
  // The SVG is the same drawing: same size, a document browsers and Inkscape open.
  pugi::xml_document svg;
  ASSERT_TRUE(svg.load_file((plain.dir / "map.svg").c_str()));
  EXPECT_STREQ(svg.document_element().name(), "svg");
  EXPECT_EQ(std::stoi(svg.document_element().attribute("width").value()), without.cols);
  EXPECT_EQ(std::stoi(svg.document_element().attribute("height").value()), without.rows);
  // The legend column (right of the map) holds text: dark pixels where the plain map has none.
  const cv::Mat legend = without(cv::Rect(without.cols - 240, 40, 230, 260));
  int dark = 0;
  for (int y = 0; y < legend.rows; ++y)
    for (int x = 0; x < legend.cols; ++x) dark += legend.at<cv::Vec3b>(y, x)[0] < 100;
  EXPECT_GT(dark, 300);

  Folder photo("map-orthophoto");
  write_red_orthophoto(photo.dir / "ortho.tif", photo.map.frame());
  std::ofstream(photo.dir / "map.json") << nlohmann::json{{"title", "with an orthophoto"}, {"basemap", (photo.dir / "ortho.tif").string()}}.dump();
  draw_map(photo.dir, photo.map, confirmed_only(photo.map));
  const cv::Mat with = cv::imread((photo.dir / "map.png").string());
  ASSERT_EQ(with.size(), without.size());
  // The map frame is about (120 + 2 x 15) x (100 + 2 x 15) m at 6 px/m: most of it red.
  EXPECT_GT(red_pixels(with), 0.6 * (150 * 6) * (130 * 6));
}

TEST(MapPicture, ABasemapThatIsNotAGeoreferencedRasterIsRefusedNamingIt) {
  const fs::path dir = sar::test::scratch_dir("map-bad-basemap");
  std::ofstream(dir / "notes.tif") << "not a raster";
  try {
    check_basemap(dir / "notes.tif");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("notes.tif"), std::string::npos) << e.what();
  }
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create((dir / "plain.tif").c_str(), 4, 4, 1, GDT_Byte, nullptr);
  GDALClose(ds);
  try {
    check_basemap(dir / "plain.tif");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no georeferencing"), std::string::npos) << e.what();
  }
  // A pixel of zero size passes a look at the header and fails only when drawn: refused now,
  // before a mission flies, since the map is drawn after landing.
  ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create((dir / "zero.tif").c_str(), 4, 4, 3, GDT_Byte, nullptr);
  double gt[6] = {13.404, 0.0, 0, 55.705, 0, 0.0};
  ds->SetGeoTransform(gt);
  OGRSpatialReference wgs84;
  wgs84.SetWellKnownGeogCS("WGS84");
  ds->SetSpatialRef(&wgs84);
  GDALClose(ds);
  try {
    check_basemap(dir / "zero.tif");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot be inverted"), std::string::npos) << e.what();
  }
  try {
    check_basemap(dir / "absent.tif");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.tif: no such file"), std::string::npos) << e.what();
  }
}

TEST(ErrorsPicture, AxesRingsTheMeanAndThe95PercentEllipse) {
  const fs::path dir = sar::test::scratch_dir("errors-picture");
  draw_errors(dir, {{1.0, 0.5}, {1.5, -0.2}, {0.4, 0.9}, {1.2, 0.1}});
  const cv::Mat img = cv::imread((dir / "errors.png").string());
  ASSERT_EQ(img.cols, 640);
  int blue = 0;  // the mean's marker and the ellipse
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      blue += p[0] > 150 && p[2] < 80;
    }
  EXPECT_GT(blue, 100);
  // The mean (1.025 N, 0.325 E) is drawn where it is: 520 px for 12 m, from the centre.
  const double px_per_m = 520.0 / 12.0;
  const cv::Vec3b at_mean = img.at<cv::Vec3b>(static_cast<int>(std::floor(320 - 1.025 * px_per_m)),
                                              static_cast<int>(std::floor(320 + 0.325 * px_per_m)));
  EXPECT_GT(at_mean[0], 150);
  EXPECT_LT(at_mean[2], 80);
}

}  // namespace
}  // namespace sar::report
