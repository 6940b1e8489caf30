#include <sar/detection/thermal.hpp>

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <boost/geometry.hpp>

#include <algorithm>
#include <cmath>
#include <map>

namespace sar::detection {
namespace {

using sar::test::GroundEllipse;
namespace bg = boost::geometry;

const geo::Camera kPal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));

View nadir_view(double altitude_m) {
  geo::VehiclePose v;
  v.position_ned_m = {0, 0, -altitude_m};
  return View{&kPal, geo::camera_pose(v, {0, geo::deg_to_rad(-90)}, {}), geo::Plane::level(0), nullptr};
}

class ThermalAtAltitude : public ::testing::TestWithParam<double> {};

// One scene per altitude: a body, a body on the border, an elongated strip, a car-sized blob and
// a small warm stone; exactly the body survives, each other for its own reason.
TEST_P(ThermalAtAltitude, ExactlyTheExpectedCandidatesSurvive) {
  const double altitude_m = GetParam();
  const View view = nadir_view(altitude_m);
  const double half_width_m = altitude_m * std::tan(geo::deg_to_rad(25));  // half the footprint across
  const double half_height_m = half_width_m * 576.0 / 768.0;
  const std::vector<GroundEllipse> scene = {
      {0.25 * half_height_m, -0.3 * half_width_m, 1.8, 0.5, geo::deg_to_rad(30)},  // body
      {0.0, half_width_m, 1.8, 0.5, 0.0},                                          // body cut by the border
      {-0.5 * half_height_m, 0.4 * half_width_m, 2.4, 0.2, geo::deg_to_rad(80)},    // too elongated
      {-0.4 * half_height_m, -0.5 * half_width_m, 4.5, 2.0, 0.0},                  // car-sized
      {0.6 * half_height_m, 0.5 * half_width_m, 0.25, 0.2, 0.0},                   // too small
  };
  const cv::Mat ck = sar::test::render_thermal_ck(view, scene);
  ThermalConfig config;
  const ThermalDetector radiometric(config, ThermalEncoding::radiometric16);
  const ThermalResult r = radiometric.detect(ck, view);
  ASSERT_EQ(r.kept, 1) << "at " << altitude_m << " m";
  const ThermalRegion& body = r.regions[0];
  const auto located = view.locate(body.centre_px);
  ASSERT_TRUE(located);
  EXPECT_NEAR(located.point_ned_m.x(), scene[0].north_m, 0.1);
  EXPECT_NEAR(located.point_ned_m.y(), scene[0].east_m, 0.1);
  EXPECT_NEAR(body.major_m, 1.8, 0.25 + 2 * body.gsd_m_per_px);
  EXPECT_NEAR(body.minor_m, 0.5, 0.15 + 2 * body.gsd_m_per_px);
  EXPECT_NEAR(body.peak_contrast, 34.0, 0.01);
  // Image u is east and v is south at yaw 0: a heading of 30 deg east of north is an image axis
  // 60 deg from +u towards -v.
  EXPECT_NEAR(std::abs(std::remainder(body.orientation_rad - geo::deg_to_rad(-60), M_PI)), 0.0, 0.1);

  std::map<RejectReason, int> reasons;
  for (std::size_t i = 1; i < r.regions.size(); ++i) ++reasons[r.regions[i].rejected];
  EXPECT_EQ(reasons[RejectReason::border], 1);
  EXPECT_EQ(reasons[RejectReason::elongated], 1);
  EXPECT_EQ(reasons[RejectReason::too_big_m], 1);
  EXPECT_EQ(reasons[RejectReason::too_small_m] + reasons[RejectReason::too_small_px], 1);
  EXPECT_EQ(r.regions.size(), 5u);
}

INSTANTIATE_TEST_SUITE_P(Altitudes, ThermalAtAltitude, ::testing::Values(20.0, 35.0, 50.0));

TEST(Thermal, Gray8RelativeThresholdFindsTheSameBody) {
  const View view = nadir_view(40);
  const std::vector<GroundEllipse> scene = {{3, -4, 1.8, 0.5, geo::deg_to_rad(100)}, {-6, 5, 4.5, 2.0, 0.0}};
  const cv::Mat grey = sar::test::to_gray8(sar::test::render_thermal_ck(view, scene), 2.0);
  const ThermalDetector detector({}, ThermalEncoding::gray8);
  const ThermalResult r = detector.detect(grey, view);
  ASSERT_EQ(r.kept, 1);
  const auto located = view.locate(r.regions[0].centre_px);
  EXPECT_NEAR(located.point_ned_m.x(), 3, 0.1);
  EXPECT_NEAR(located.point_ned_m.y(), -4, 0.1);
  EXPECT_GT(r.threshold, 10.0);
}

// The seed search smooths only the rows near a pixel at the seed contrast, or the whole frame when
// most rows hold one: single pixels down one edge, in every band of rows, warm enough to count but
// too small to seed after smoothing (a pixel keeps a sixth of its contrast), must not move the body.
TEST(Thermal, TheBodyIsTheSameWhetherFewOrManyRowsHoldWarmPixels) {
  const View view = nadir_view(40);
  const cv::Mat grey = sar::test::to_gray8(sar::test::render_thermal_ck(view, {{3, -4, 1.8, 0.5, 0.7}}), 2.0);
  const ThermalDetector detector({}, ThermalEncoding::gray8);
  const ThermalResult few = detector.detect(grey, view);
  ASSERT_EQ(few.kept, 1);
  cv::Mat specked = grey.clone();
  const int speck_contrast = static_cast<int>(2 * few.threshold);
  for (int y = 4; y < specked.rows; y += 8)
    specked.at<uchar>(y, 12) = cv::saturate_cast<uchar>(specked.at<uchar>(y, 12) + speck_contrast);
  const ThermalResult many = detector.detect(specked, view);
  ASSERT_EQ(many.kept, 1);
  EXPECT_LT(many.threshold, speck_contrast);
  const ThermalRegion &a = few.regions[0], &b = many.regions[0];
  EXPECT_EQ(a.area_px, b.area_px);
  EXPECT_EQ(a.bbox_px, b.bbox_px);
  EXPECT_DOUBLE_EQ(a.centre_px.x(), b.centre_px.x());
  EXPECT_DOUBLE_EQ(a.centre_px.y(), b.centre_px.y());
  EXPECT_DOUBLE_EQ(a.peak_contrast, b.peak_contrast);
  EXPECT_EQ(few.regions.size(), many.regions.size());  // the specks seeded nothing
}

// Two people lying head to foot under the camera, centres 1.2 m apart, are one warm strip too long
// for a body but as narrow as one: with max_bodies_in_line 2 it is cut into two candidates, each
// near a body; by default (1) nothing is cut. A strip as wide as a body but three bodies long is
// cut only when three are allowed; a warm pipe (0.2 m wide) is not cut at all.
TEST(Thermal, TwoBodiesHeadToFootAreTwoCandidatesWhenCutsAreAllowed) {
  const View view = nadir_view(40);
  ThermalConfig two;
  two.max_bodies_in_line = 2;
  const std::vector<GroundEllipse> pair = {{-0.6, 0.5, 1.8, 0.5, 0.0}, {0.6, 0.5, 1.8, 0.5, 0.0}};
  for (const ThermalEncoding encoding : {ThermalEncoding::gray8, ThermalEncoding::radiometric16}) {
    SCOPED_TRACE(encoding == ThermalEncoding::gray8 ? "8-bit" : "radiometric");
    const cv::Mat ck = sar::test::render_thermal_ck(view, pair);
    const cv::Mat frame = encoding == ThermalEncoding::gray8 ? sar::test::to_gray8(ck, 2.0) : ck;
    const ThermalResult r = ThermalDetector(two, encoding).detect(frame, view);
    ASSERT_EQ(r.kept, 2);
    std::vector<double> north_m;
    for (int i = 0; i < r.kept; ++i) {
      const auto at = view.locate(r.regions[static_cast<std::size_t>(i)].centre_px);
      ASSERT_TRUE(at);
      EXPECT_NEAR(at.point_ned_m.y(), 0.5, 0.1);
      north_m.push_back(at.point_ned_m.x());
    }
    std::sort(north_m.begin(), north_m.end());
    EXPECT_NEAR(north_m[0], -0.6, 0.3);
    EXPECT_NEAR(north_m[1], 0.6, 0.3);
    EXPECT_TRUE(std::any_of(r.regions.begin(), r.regions.end(), [](const ThermalRegion& g) {
      return g.rejected == RejectReason::too_big_m && g.major_m > 2.8;
    }));  // the whole strip stays rejected beside its pieces
    EXPECT_EQ(ThermalDetector({}, encoding).detect(frame, view).kept, 0);
  }
  const cv::Mat strip = sar::test::render_thermal_ck(view, {{0, 0, 6.0, 1.2, 0.0}});
  EXPECT_EQ(ThermalDetector(two, ThermalEncoding::radiometric16).detect(strip, view).kept, 0);
  ThermalConfig three;
  three.max_bodies_in_line = 3;
  EXPECT_EQ(ThermalDetector(three, ThermalEncoding::radiometric16).detect(strip, view).kept, 3);
  const cv::Mat pipe = sar::test::render_thermal_ck(view, {{0, 0, 3.2, 0.2, 0.0}});
  const ThermalResult piped = ThermalDetector(three, ThermalEncoding::radiometric16).detect(pipe, view);
  EXPECT_EQ(piped.kept, 0);
  ASSERT_EQ(piped.regions.size(), 1u);
  EXPECT_EQ(piped.regions[0].rejected, RejectReason::elongated);
}

TEST(Thermal, FlatNoiseGivesNoCandidates) {
  const View view = nadir_view(40);
  cv::Mat noise(576, 768, CV_8U);
  cv::RNG(3).fill(noise, cv::RNG::NORMAL, 90, 3);
  const ThermalDetector detector({}, ThermalEncoding::gray8);
  EXPECT_EQ(detector.detect(noise, view).kept, 0);
}

TEST(Thermal, TooColdForTheBodyBandIsIgnored) {
  const View view = nadir_view(30);
  const cv::Mat ck = sar::test::render_thermal_ck(view, {{0, 0, 1.8, 0.5, 0.0, 20.0}});  // cold dummy
  const ThermalDetector detector({}, ThermalEncoding::radiometric16);
  EXPECT_EQ(detector.detect(ck, view).kept, 0);
}

TEST(Thermal, BadConfigurationIsRejectedWithTheKey) {
  ThermalConfig c;
  c.min_axis_ratio = 2.0;
  try {
    ThermalDetector d(c, ThermalEncoding::gray8);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("detection.thermal.min_axis_ratio"), std::string::npos) << e.what();
  }
}

// T_frame's footprint: the frame inset by half the colour window (0.7 body lengths) and the
// position margin, so a location on the rim, where no body could be classified whole, earns nothing.
TEST(ObservedFootprint, InsetByHalfAWindowAndTheMarginAndCutAtTheRange) {
  const View view = nadir_view(40);
  const double width_m = 2 * 40 * std::tan(geo::deg_to_rad(25)), height_m = width_m * 576 / 768;
  const double inset_m = 0.7 * 1.8 + 2.0;
  const geo::Polygon f = observed_footprint(view, 1.8, 2.0);
  EXPECT_NEAR(bg::area(f), (width_m - 2 * inset_m) * (height_m - 2 * inset_m), 0.02 * width_m * height_m);
  EXPECT_TRUE(geo::contains(f, 0, 0));
  EXPECT_TRUE(geo::contains(f, 0, width_m / 2 - inset_m - 0.3));
  EXPECT_FALSE(geo::contains(f, 0, width_m / 2 - inset_m + 0.3));  // east rim: no T_frame
  EXPECT_FALSE(geo::contains(f, height_m / 2 - 1.0, 0));             // north rim
  EXPECT_NEAR(bg::area(observed_footprint(view, 1.8, 0.0)), (width_m - 2.52) * (height_m - 2.52), 0.02 * width_m * height_m);
  // Looking 5 degrees below the horizon from 40 m: the far edge is cut at 1 km.
  geo::VehiclePose v;
  v.position_ned_m = {0, 0, -40};
  const View shallow{&kPal, geo::camera_pose(v, {0, geo::deg_to_rad(-5)}, {}), geo::Plane::level(0), nullptr};
  double far_m = 0;
  const geo::Polygon far = observed_footprint(shallow, 1.8, 2.0);
  for (const auto& p : far.outer()) far_m = std::max(far_m, std::hypot(p.x(), p.y()));
  EXPECT_GT(far_m, 900.0);
  EXPECT_LT(far_m, 1000.0 * 1.01 / std::cos(geo::deg_to_rad(25)));
}

}  // namespace
}  // namespace sar::detection
