// Rendering: a marker at a known position appears where geo/ projects it (both cameras, with and
// without lens distortion); frames repeat for a seed; thermal output formats.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/projection.hpp>
#include <sar/sim/render.hpp>

using namespace sar;
using nlohmann::json;

namespace {

const geo::Geodetic kOrigin{55.6950, 13.4440, 60.0};

json marker_json(double lat, double lon) {
  return {{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
          {"distractors",
           {{{"lat", lat},
             {"lon", lon},
             {"kind", "fire"},
             {"length_m", 0.6},
             {"width_m", 0.6},
             {"temperature_c", 300}}}}};
}

sim::World marker_world(double lat, double lon) { return sim::parse_world(marker_json(lat, lon), "marker.json"); }

// Rolling hills, 10 m posts over 400 x 400 m around the origin: slopes up to about 25 %.
json hills() {
  json heights = json::array();
  for (int r = 0; r < 41; ++r)
    for (int c = 0; c < 41; ++c) heights.push_back(6.0 * std::sin(0.35 * r) * std::cos(0.27 * c) + 0.1 * c);
  return {{"type", "grid"}, {"south_west_north_m", -200.0}, {"south_west_east_m", -200.0}, {"spacing_m", 10.0},
          {"rows", 41}, {"cols", 41}, {"heights_m", heights}};
}

// The marker world on level ground and on the hills.
struct FlatAndHilly {
  sim::World flat, hilly;
};
FlatAndHilly marker_worlds() {
  json w = marker_json(55.69512, 13.44415);
  FlatAndHilly worlds{sim::parse_world(w, "flat.json"), {}};
  w["terrain"] = hills();
  worlds.hilly = sim::parse_world(w, "hills.json");
  return worlds;
}

// No sensor noise, radiometric thermal (no automatic gain to follow the view): frames that only
// the geometry changes.
sim::RenderConfig quiet_config() {
  sim::RenderConfig quiet;
  quiet.colour_noise_sd = quiet.thermal_noise_sd_c = 0.0;
  quiet.radiometric = true;
  return quiet;
}

// Centroid of the pixels selected by a mask.
Eigen::Vector2d centroid(const cv::Mat& mask) {
  const cv::Moments m = cv::moments(mask, true);
  return {m.m10 / m.m00, m.m01 / m.m00};
}

geo::CameraPose pose_of(const Eigen::Vector3d& position, double yaw_deg, double tilt_deg,
                        const geo::CameraMounting& mounting = {}) {
  geo::VehiclePose v;
  v.position_ned_m = position;
  v.attitude.yaw_rad = geo::deg_to_rad(yaw_deg);
  v.attitude.roll_rad = geo::deg_to_rad(2.0);
  return geo::camera_pose(v, {geo::deg_to_rad(5.0), geo::deg_to_rad(tilt_deg)}, mounting);
}

geo::Camera distorted() {
  geo::CameraIntrinsics k = geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50));
  k.distortion = {-0.12, 0.03, 0.001, -0.0005, 0.0};
  return geo::Camera(k);
}

}  // namespace

namespace {

// The marker's centroid in both cameras (nadir, oblique, the colour camera's own mounting, the
// horizon in view, a distorting lens far from the centre) against geo/'s projection of its true
// position.
void expect_marker_where_geo_projects_it(const sim::World& world) {
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  const sim::RenderConfig quiet = quiet_config();
  sim::Renderer renderer(ortho, world, quiet, 1);
  sim::RenderConfig every_pixel = quiet;  // a thermal detector with as many pixels as the frame
  every_pixel.thermal_detector_scale = 1.0;
  sim::Renderer full_detector(ortho, world, every_pixel, 1);
  const Eigen::Vector2d marker_ne = world.distractors[0].position_ne_m;
  const Eigen::Vector3d marker(marker_ne.x(), marker_ne.y(), -world.ground_up_m(marker_ne.x(), marker_ne.y()));
  geo::CameraMounting colour_mount;  // the colour camera sits 0.3 m aside, turned 2 deg
  colour_mount.camera_offset_ptu_m = {0.0, 0.3, 0.0};
  colour_mount.rotation_ptu_from_camera =
      Eigen::AngleAxisd(geo::deg_to_rad(2.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  struct Case {
    const char* name;
    geo::Camera camera;
    geo::CameraPose pose;
  };
  const Eigen::Vector3d above(marker_ne.x() - 6.0, marker_ne.y() + 4.0, -40.0);
  const std::vector<Case> cases = {
      {"thermal nadir", pal, pose_of(above, 30, -90)},
      {"thermal oblique", pal, pose_of(above - Eigen::Vector3d(25, 0, 0), 0, -60)},
      {"colour, own mounting", pal, pose_of(above, 30, -90, colour_mount)},
      // Tilted 15 deg down, the horizon in the top of the view (the renderer's exact-homography
      // path), the marker 86 m ahead.
      {"horizon in view", pal, pose_of(marker + Eigen::Vector3d(-86, 0, -40), 0, -15)},
  };
  // The distorting lens with the marker far from the image centre (where distortion is largest).
  std::vector<Case> all = cases;
  for (double dn = -20; dn <= 20 && all.size() == cases.size(); dn += 2)
    for (double de = -20; de <= 20 && all.size() == cases.size(); de += 2) {
      const geo::CameraPose p = pose_of(marker + Eigen::Vector3d(dn, de, -40.0), 120, -90);
      const auto px = geo::project_to_pixel(distorted(), p, marker);
      if (px && px->x() > 60 && px->x() < 708 && px->y() > 60 && px->y() < 516 &&
          (*px - Eigen::Vector2d(383.5, 287.5)).norm() > 250)
        all.push_back({"distorting lens", distorted(), p});
    }
  ASSERT_EQ(all.size(), cases.size() + 1);
  for (const auto& c : all) {
    const auto expected = geo::project_to_pixel(c.camera, c.pose, marker);
    ASSERT_TRUE(expected) << c.name;
    for (sim::Renderer* r : {&renderer, &full_detector}) {
      const char* detector = r == &renderer ? " (default detector)" : " (detector at frame resolution)";
      const cv::Mat t = r->thermal(c.camera, c.pose);
      ASSERT_EQ(t.type(), CV_16UC1);
      ASSERT_EQ(t.size(), cv::Size(c.camera.width_px(), c.camera.height_px()));
      cv::Mat hot = t > (150.0 + 273.15) * 100.0;
      ASSERT_GT(cv::countNonZero(hot), 4) << c.name << detector;
      EXPECT_LE((centroid(hot) - *expected).norm(), 0.5)
          << c.name << detector << ": at " << centroid(hot).transpose() << ", expected " << expected->transpose();
    }
    const cv::Mat rgb = renderer.colour(c.camera, c.pose);
    std::vector<cv::Mat> ch;
    cv::split(rgb, ch);
    cv::Mat orange = (ch[2] > 200) & (ch[0] < 100);
    ASSERT_GT(cv::countNonZero(orange), 4) << c.name;
    EXPECT_LE((centroid(orange) - *expected).norm(), 0.5) << c.name;
  }
}

}  // namespace

TEST(Render, MarkerAppearsWhereGeoProjectsIt) { expect_marker_where_geo_projects_it(marker_world(55.69512, 13.44415)); }

// A world too large to paint is refused naming what lies farthest out (a body put 0.3 deg of
// latitude, 33 km, away by a typing slip), before any raster is allocated.
TEST(Render, WorldTooLargeToPaintNamesItsFarthestObject) {
  json w = marker_json(55.69512, 13.44415);
  w["bodies"] = {{{"id", "near"}, {"lat", 55.6951}, {"lon", 13.4441}},
                 {{"id", "slip"}, {"lat", 55.9951}, {"lon", 13.4441}}};
  const sim::World world = sim::parse_world(w, "slip.json");
  try {
    const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
    ADD_FAILURE() << "a 33 km world was painted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bodies[1] lies 33"), std::string::npos) << e.what();
  }
}

// A cover polygon's holes are not that cover: a courtyard of grass inside a roof is grass (the roof
// was painted over it, and four bodies on the grass lay on a roof warmer than them: 0 of 4 found).
TEST(Render, AHoleInACoverPolygonKeepsTheGroundBelow) {
  json w = marker_json(55.69512, 13.44415);
  const double lat = kOrigin.lat_deg, lon = kOrigin.lon_deg;
  auto ring = [&](double dlat, double dlon) {
    return json::array({json::array({lon - dlon, lat - dlat}), json::array({lon + dlon, lat - dlat}),
                        json::array({lon + dlon, lat + dlat}), json::array({lon - dlon, lat + dlat}),
                        json::array({lon - dlon, lat - dlat})});
  };
  w["ground_cover"] = json::array(
      {{{"class", "roof"},
        {"polygon", {{"type", "Polygon"}, {"coordinates", {ring(5e-4, 8e-4), ring(2e-4, 3e-4)}}}}}});
  const sim::World world = sim::parse_world(w, "courtyard.json");
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  auto mean_c = [&](double north_m, double east_m) {
    const Eigen::Vector2d px = ortho.to_raster(north_m, east_m);
    const cv::Rect box(static_cast<int>(px.x()) - 20, static_cast<int>(px.y()) - 20, 41, 41);
    return cv::mean(ortho.temperature_c()(box))[0];
  };
  EXPECT_NEAR(mean_c(0, 0), 22.0, 1.0) << "the courtyard is grass";
  EXPECT_NEAR(mean_c(40, 0), 35.0, 1.0) << "the roof round it";
}

// A world larger than the pixel budget is painted coarser than 5 cm, not refused, with its objects
// where they lie (a budget of 10 Mpx here; 100 Mpx, about 2 GB, in the simulator).
TEST(Render, AWorldLargerThanThePixelBudgetIsPaintedCoarserNotRefused) {
  json w = marker_json(55.69512, 13.44415);
  w["distractors"].push_back({{"lat", 55.6971}, {"lon", 13.44735}, {"kind", "car"}, {"temperature_c", 45}});
  const sim::World world = sim::parse_world(w, "wide.json");  // the car 234 m north, 210 m east
  sim::OrthoConfig config;
  config.pixel_budget = 10e6;
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{}, config);
  EXPECT_GT(ortho.resolution_m(), 0.10);
  EXPECT_LT(ortho.resolution_m(), 0.12);
  EXPECT_LE(static_cast<double>(ortho.colour().total()), 10e6);
  for (const auto& d : world.distractors) {
    const Eigen::Vector2d px = ortho.to_raster(d.position_ne_m.x(), d.position_ne_m.y());
    const float t = ortho.temperature_c().at<float>(static_cast<int>(std::lround(px.y())),
                                                    static_cast<int>(std::lround(px.x())));
    EXPECT_NEAR(t, d.temperature_c, 5.0) << sim::to_string(d.kind);
  }
}

TEST(Render, ThermalDetectorHasFewerPixelsThanTheFrame) {
  // A 768 x 576 stream from a 384 x 288 detector: the same scene, without the detail finer than
  // the detector's pitch; a hot spot of one detector pixel loses its peak; the scale is checked.
  sim::World world = marker_world(55.69512, 13.44415);
  world.distractors[0].length_m = world.distractors[0].width_m = 0.1;  // one detector pixel at 40 m
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  sim::RenderConfig coarse, fine;
  coarse.thermal_noise_sd_c = fine.thermal_noise_sd_c = 0.0;
  coarse.radiometric = fine.radiometric = true;
  fine.thermal_detector_scale = 1.0;
  ASSERT_EQ(coarse.thermal_detector_scale, 0.5);  // the default
  sim::Renderer a(ortho, world, coarse, 1), b(ortho, world, fine, 1);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const Eigen::Vector2d m = world.distractors[0].position_ne_m;
  const geo::CameraPose pose = pose_of({m.x() - 3.0, m.y() + 2.0, -40.0}, 20, -90);
  cv::Mat ta, tb;
  a.thermal(pal, pose).convertTo(ta, CV_64F, 0.01, -273.15);
  b.thermal(pal, pose).convertTo(tb, CV_64F, 0.01, -273.15);
  ASSERT_EQ(ta.size(), tb.size());
  // The same scene: the ground agrees once detail finer than a few pixels is blurred away, and
  // differs in that detail (the ground's grain is 0.6 deg C per 5 cm).
  const cv::Rect ground(0, 0, 300, 200);
  cv::Mat sa, sb;
  cv::GaussianBlur(ta, sa, cv::Size(0, 0), 3.0);
  cv::GaussianBlur(tb, sb, cv::Size(0, 0), 3.0);
  const double coarse_diff = cv::mean(cv::abs(sa(ground) - sb(ground)))[0];
  const double fine_diff = cv::mean(cv::abs(ta(ground) - tb(ground)))[0];
  EXPECT_LT(coarse_diff, 0.4 * fine_diff) << coarse_diff << " deg C apart after blurring, " << fine_diff << " before";
  // The spot's heat spread over a detector pixel: a lower peak (225 against 276 deg C when written).
  double peak_a = 0, peak_b = 0;
  cv::minMaxLoc(ta, nullptr, &peak_a);
  cv::minMaxLoc(tb, nullptr, &peak_b);
  EXPECT_LT(peak_a, 0.9 * peak_b) << peak_a << " against " << peak_b << " deg C";
  for (double bad : {0.0, -0.5, 1.5, std::nan("")}) {
    sim::RenderConfig c = coarse;
    c.thermal_detector_scale = bad;
    sim::Renderer r(ortho, world, c, 1);
    try {
      (void)r.thermal(pal, pose);
      ADD_FAILURE() << "scale " << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("thermal_detector_scale"), std::string::npos) << e.what();
    }
  }
}

TEST(Render, MarkerOnTerrainAppearsWhereGeoProjectsIt) {
  const sim::World world = marker_worlds().hilly;
  const Eigen::Vector2d m = world.distractors[0].position_ne_m;
  ASSERT_GT(std::abs(world.ground_up_m(m.x(), m.y())), 1.0);  // the marker is off the origin's plane
  expect_marker_where_geo_projects_it(world);
}

TEST(Render, TerrainMovesTheGroundAgainstTheFlatView) {
  // The same marker seen from the same pose lands elsewhere in the frame when the ground under it
  // rises: what the detector's flat-ground assumption gets wrong on real terrain.
  const auto [flat, hilly] = marker_worlds();
  const sim::RenderConfig quiet = quiet_config();
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const Eigen::Vector2d m = flat.distractors[0].position_ne_m;
  const geo::CameraPose pose = pose_of({m.x() - 15.0, m.y() + 4.0, -40.0}, 0, -70);
  Eigen::Vector2d at[2];
  int k = 0;
  for (const sim::World* world : {&flat, &hilly}) {
    const sim::Orthomosaic ortho(*world, std::vector<sim::PedestrianCrop>{});
    sim::Renderer renderer(ortho, *world, quiet, 1);
    const cv::Mat hot = renderer.thermal(pal, pose) > (150.0 + 273.15) * 100.0;
    ASSERT_GT(cv::countNonZero(hot), 4);
    at[k++] = centroid(hot);
  }
  const double up = hilly.ground_up_m(m.x(), m.y());
  const auto expected = geo::project_to_pixel(pal, pose, {m.x(), m.y(), -up});
  ASSERT_TRUE(expected);
  EXPECT_LE((at[1] - *expected).norm(), 0.5);
  EXPECT_GT((at[1] - at[0]).norm(), 10.0) << "the hill moved the marker by " << (at[1] - at[0]).norm() << " px";
}

namespace {

geo::CameraPose nadir_at(const Eigen::Vector2d& ne_m, double yaw_deg) {
  geo::VehiclePose v;
  v.position_ned_m = {ne_m.x(), ne_m.y(), -40.0};
  v.attitude.yaw_rad = geo::deg_to_rad(yaw_deg);
  return geo::camera_pose(v, {0.0, -M_PI / 2}, {});
}

// Mean absolute difference per pixel and channel.
double mean_difference(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L1) / (static_cast<double>(a.total()) * a.channels());
}

}  // namespace

// The renderer keeps the part of the raster in view between frames and stores it transposed when
// the image's rows run along the raster's columns: neither may change what a frame shows. A
// nadir view at 45 deg heading is where the transposition switches, so 45 -/+ 0.001 deg take the
// two paths to almost the same view; a second frame 0.4 m on reuses the first one's copy.
TEST(Render, KeptAndTransposedWindowsGiveTheSameFrame) {
  const auto [flat, hilly] = marker_worlds();
  const sim::RenderConfig quiet = quiet_config();
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  for (const sim::World* world : {&flat, &hilly}) {
    const char* name = world == &flat ? "flat" : "hills";
    const sim::Orthomosaic ortho(*world, std::vector<sim::PedestrianCrop>{});
    const Eigen::Vector2d m = world->distractors[0].position_ne_m;
    sim::Renderer below(ortho, *world, quiet, 1), above(ortho, *world, quiet, 1), turned(ortho, *world, quiet, 1);
    const cv::Mat c0 = below.colour(pal, nadir_at(m, 45 - 1e-3)), c1 = above.colour(pal, nadir_at(m, 45 + 1e-3));
    const cv::Mat t0 = below.thermal(pal, nadir_at(m, 45 - 1e-3)), t1 = above.thermal(pal, nadir_at(m, 45 + 1e-3));
    // The paths differ by the rounding of sampling positions: 0.06-0.07 grey levels and
    // 0.006 deg C on average here. A real change of view, one degree more, changes 70 times more.
    const cv::Mat c2 = turned.colour(pal, nadir_at(m, 46)), t2 = turned.thermal(pal, nadir_at(m, 46));
    EXPECT_LT(mean_difference(c0, c1), 0.15) << name;
    EXPECT_LT(mean_difference(t0, t1), 1.5) << name;  // counts of 0.01 deg C
    EXPECT_GT(mean_difference(c0, c2), 20 * mean_difference(c0, c1)) << name;
    EXPECT_GT(mean_difference(t0, t2), 20 * mean_difference(t0, t1)) << name;

    // 0.4 m on (a frame at 10 m/s and 25 Hz) from the kept window, and from a fresh renderer.
    for (const double yaw : {10.0, 100.0}) {
      sim::Renderer flying(ortho, *world, quiet, 1), fresh(ortho, *world, quiet, 1);
      (void)flying.colour(pal, nadir_at(m, yaw));
      (void)flying.thermal(pal, nadir_at(m, yaw));
      const Eigen::Vector2d on = m + Eigen::Vector2d(0.4 * std::cos(geo::deg_to_rad(yaw)), 0.4 * std::sin(geo::deg_to_rad(yaw)));
      EXPECT_LT(mean_difference(flying.colour(pal, nadir_at(on, yaw)), fresh.colour(pal, nadir_at(on, yaw))), 0.01)
          << name << " at " << yaw << " deg";
      EXPECT_LT(mean_difference(flying.thermal(pal, nadir_at(on, yaw)), fresh.thermal(pal, nadir_at(on, yaw))), 0.01)
          << name << " at " << yaw << " deg";
    }
  }
}

// Where the view is a similarity (level, looking straight down) the renderer blurs the ground raster
// instead of each frame: the frame must look as blurring the sharp frame does. An oblique view
// takes the frame-blur path and gives exactly that.
TEST(Render, OpticsBlurOnTheRasterMatchesBlurOnTheFrame) {
  const sim::World world = marker_world(55.69512, 13.44415);
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const Eigen::Vector2d m = world.distractors[0].position_ne_m;
  sim::RenderConfig sharp;
  sharp.colour_noise_sd = 0.0;
  sharp.optics_blur_px = 0.0;
  sim::RenderConfig blurred = sharp;
  blurred.optics_blur_px = 0.7;
  auto blur = [](const cv::Mat& img, double sigma_px) {
    cv::Mat out;
    cv::GaussianBlur(img, out, cv::Size(3, 3), sigma_px);
    return out;
  };
  for (const auto& [name, pose] :
       {std::pair{"nadir", nadir_at(m, 30)}, std::pair{"oblique", pose_of({m.x() - 25, m.y(), -40}, 0, -60)}}) {
    sim::Renderer a(ortho, world, sharp, 1), b(ortho, world, blurred, 1);
    const cv::Mat plain = a.colour(pal, pose), rendered = b.colour(pal, pose);
    const double off = mean_difference(rendered, blur(plain, 0.7));
    if (std::string(name) == "oblique") {
      EXPECT_EQ(off, 0.0) << "an oblique view is blurred as a frame";
      continue;
    }
    // Resampling and blurring do not commute exactly for texture at the raster's finest scale
    // (0.42 grey levels here, 13 % of what the blur changes), but the blur is the configured one:
    // nearer to the 0.7 px frame blur than to 0.6 or 0.8 px.
    EXPECT_LT(off, 0.2 * mean_difference(plain, blur(plain, 0.7))) << name;
    EXPECT_LT(off, mean_difference(rendered, blur(plain, 0.6))) << name;
    EXPECT_LT(off, mean_difference(rendered, blur(plain, 0.8))) << name;
  }
}

// Colour sensor noise: zero-mean with the configured spread, on top of the noiseless frame.
TEST(Render, ColourNoiseHasTheConfiguredSpread) {
  const sim::World world = marker_world(55.69512, 13.44415);
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const geo::CameraPose pose = nadir_at(world.distractors[0].position_ne_m, 20);
  sim::RenderConfig quiet;
  quiet.colour_noise_sd = 0.0;
  sim::Renderer clean(ortho, world, quiet, 1);
  const cv::Mat reference = clean.colour(pal, pose);
  for (const double sd : {3.0, 12.0}) {
    sim::RenderConfig noisy = quiet;
    noisy.colour_noise_sd = sd;
    sim::Renderer r(ortho, world, noisy, 7);
    cv::Mat a, b;
    r.colour(pal, pose).convertTo(a, CV_32F);
    reference.convertTo(b, CV_32F);
    cv::Scalar mean, spread;
    const cv::Mat difference = a - b;
    cv::meanStdDev(difference.reshape(1), mean, spread);
    EXPECT_NEAR(mean[0], 0.0, 0.05 * sd) << sd;
    EXPECT_NEAR(spread[0], sd, 0.05 * sd) << sd;
  }
}

TEST(Render, SameSeedSameFramesOtherSeedOtherNoise) {
  const sim::World world = marker_world(55.69512, 13.44415);
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  sim::Renderer a(ortho, world, {}, 5), b(ortho, world, {}, 5), c(ortho, world, {}, 6);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const geo::CameraPose pose = pose_of({0, 0, -40}, 10, -90);
  const cv::Mat ta = a.thermal(pal, pose), tb = b.thermal(pal, pose), tc = c.thermal(pal, pose);
  EXPECT_EQ(ta.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(ta, tb, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(ta, tc, cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(a.colour(pal, pose), b.colour(pal, pose), cv::NORM_INF), 0.0);
}

TEST(Render, CoverSetsColourAndTemperature) {
  json doc = {{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
              {"ground_cover",
               {{{"class", "water"},
                 {"polygon",
                  {{"type", "Polygon"},
                   {"coordinates",
                    {{{13.4440, 55.6950},
                      {13.4450, 55.6950},
                      {13.4450, 55.6956},
                      {13.4440, 55.6956},
                      {13.4440, 55.6950}}}}}}}}}};
  const sim::World world = sim::parse_world(doc, "cover.json");
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  const Eigen::Vector2d water = ortho.to_raster(30.0, 30.0), grass = ortho.to_raster(-30.0, -30.0);
  EXPECT_NEAR(ortho.temperature_c().at<float>(int(water.y()), int(water.x())), 14.0, 3.0);
  EXPECT_NEAR(ortho.temperature_c().at<float>(int(grass.y()), int(grass.x())), 22.0, 6.0);
  const sim::World with_body = sim::parse_world({{"origin", {{"lat", 55.7}, {"lon", 13.4}, {"alt_m", 0}}},
                                                 {"bodies", {{{"lat", 55.7}, {"lon", 13.4}}}}},
                                                "b.json");
  EXPECT_THROW(sim::Orthomosaic(with_body, std::vector<sim::PedestrianCrop>{}), InputError);  // bodies need walker crops
}

TEST(Render, HotObjectsHaveAHaloIn8BitThermal) {
  sim::World world = marker_world(55.69512, 13.44415);
  world.distractors[0].temperature_c = 45.0;  // warm, so the gain keeps the grass in range
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  sim::RenderConfig with, without;
  with.thermal_noise_sd_c = without.thermal_noise_sd_c = 0.0;
  with.halo_gain = 0.5;
  without.halo_gain = 0.0;
  sim::Renderer a(ortho, world, with, 1), b(ortho, world, without, 1);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const Eigen::Vector2d m = world.distractors[0].position_ne_m;
  const geo::CameraPose pose = pose_of({m.x(), m.y(), -30.0}, 0, -90);
  const auto centre = geo::project_to_pixel(pal, pose, {m.x(), m.y(), 0.0});
  ASSERT_TRUE(centre);
  // Mean grey of a ring around the marker against the ground farther out, each image in its own
  // gain: the halo darkens the ring.
  auto ring_minus_far = [&](const cv::Mat& img) {
    cv::Mat ring(img.size(), CV_8U, cv::Scalar(0)), far(img.size(), CV_8U, cv::Scalar(0));
    const cv::Point c(static_cast<int>(centre->x()), static_cast<int>(centre->y()));
    cv::circle(ring, c, 22, cv::Scalar(255), cv::FILLED);
    cv::circle(ring, c, 12, cv::Scalar(0), cv::FILLED);
    cv::circle(far, c, 120, cv::Scalar(255), cv::FILLED);
    cv::circle(far, c, 60, cv::Scalar(0), cv::FILLED);
    return cv::mean(img, ring)[0] - cv::mean(img, far)[0];
  };
  const double halo = ring_minus_far(a.thermal(pal, pose)), plain = ring_minus_far(b.thermal(pal, pose));
  // (The ground's own texture makes the ring differ from the far ground a little either way.)
  EXPECT_LT(halo, plain - 3.0) << "grey levels: with halo " << halo << ", without " << plain;
}

TEST(Render, MotionDuringTheExposureSmearsAlongIt) {
  const sim::World world = marker_world(55.69512, 13.44415);
  const sim::Orthomosaic ortho(world, std::vector<sim::PedestrianCrop>{});
  sim::RenderConfig quiet;
  quiet.thermal_noise_sd_c = 0.0;
  quiet.radiometric = true;
  sim::Renderer r(ortho, world, quiet, 1);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50)));
  const Eigen::Vector2d m = world.distractors[0].position_ne_m;
  const geo::CameraPose pose = pose_of({m.x(), m.y(), -30.0}, 0, -90);
  // 0.5 m further south at the start of the exposure: about 14 px at 30 m.
  const sim::Exposure exposure{pose_of({m.x() - 0.5, m.y(), -30.0}, 0, -90)};
  auto hot_extent = [](const cv::Mat& t) {
    const cv::Mat hot = t > (40.0 + 273.15) * 100.0;
    const cv::Rect box = cv::boundingRect(hot);
    return std::pair<int, int>{box.width, box.height};
  };
  const auto still = hot_extent(r.thermal(pal, pose));
  const auto moving = hot_extent(r.thermal(pal, pose, &exposure));
  const auto ahead = geo::project_to_pixel(pal, pose, {m.x(), m.y(), 0.0});
  const auto behind = geo::project_to_pixel(pal, exposure.start, {m.x(), m.y(), 0.0});
  ASSERT_TRUE(ahead && behind);
  const Eigen::Vector2d d = (*behind - *ahead).cwiseAbs();
  ASSERT_GT(d.norm(), 10.0);
  // The blob grows along the motion by about its length and hardly across it.
  const bool along_x = d.x() > d.y();
  const int grow_along = along_x ? moving.first - still.first : moving.second - still.second;
  const int grow_across = along_x ? moving.second - still.second : moving.first - still.first;
  EXPECT_GT(grow_along, 0.5 * d.norm());
  EXPECT_LE(std::abs(grow_across), 2);
  // The smeared blob lies between where the marker was at the start and where it is at the end
  // of the exposure (its time average), not beyond the end.
  const cv::Mat hot = r.thermal(pal, pose, &exposure) > (40.0 + 273.15) * 100.0;
  const Eigen::Vector2d mid = 0.5 * (*ahead + *behind);
  EXPECT_LE((centroid(hot) - mid).norm(), 1.5) << "centroid " << centroid(hot).transpose() << ", midway "
                                               << mid.transpose();
}
