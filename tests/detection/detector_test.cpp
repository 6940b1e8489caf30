#include <sar/detection/detector.hpp>
#include <sar/detection/region_model.hpp>
#include <sar/tools/commands.hpp>
#include <sar/tools/thermal_eval.hpp>

#include "synthetic.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

namespace sar::detection {
namespace {

const geo::Geodetic kOrigin{55.7, 13.4, 60.0};

CameraRig pal_rig() {
  geo::CameraMounting colour_mount;
  colour_mount.camera_offset_ptu_m = {0.0, 0.12, 0.0};  // colour camera beside the thermal one
  return CameraRig{geo::Camera(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50))), {},
                   geo::Camera(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50))), colour_mount};
}

bool cascades_present() {
  return std::filesystem::exists(BodyClassifier::default_cascade_dir() / "haarcascade_fullbody.xml");
}

struct Scene {
  FramePair pair;
  View thermal_view;
};

Scene make_scene(const CameraRig& rig, const geo::VehiclePose& vehicle, const geo::PtuAngles& ptu,
                 const std::vector<sar::test::GroundEllipse>& bodies) {
  Scene s;
  s.pair.vehicle = vehicle;
  s.pair.ptu = ptu;
  s.thermal_view = View{&rig.thermal, geo::camera_pose(vehicle, ptu, rig.thermal_mount), geo::Plane::level(0), nullptr};
  s.pair.thermal = sar::test::render_thermal_ck(s.thermal_view, bodies);
  s.pair.colour = cv::Mat(rig.colour.height_px(), rig.colour.width_px(), CV_8UC3, cv::Scalar(60, 100, 80));
  return s;
}

class Geolocation : public ::testing::TestWithParam<std::tuple<double, double, double>> {};

TEST_P(Geolocation, CandidatesWithin10cmOfTruth) {
  if (!cascades_present()) GTEST_SKIP() << "Kruppa cascades (opencv-data) not installed";
  const auto [altitude_m, tilt_deg, yaw_deg] = GetParam();
  const CameraRig rig = pal_rig();
  DetectorConfig config;
  config.encoding = ThermalEncoding::radiometric16;
  Detector detector(rig, geo::LocalFrame(kOrigin), geo::Plane::level(0), config);
  geo::VehiclePose vehicle;
  vehicle.position_ned_m = {12, -7, -altitude_m};
  vehicle.attitude = {geo::deg_to_rad(2), geo::deg_to_rad(-1.5), geo::deg_to_rad(yaw_deg)};
  const geo::PtuAngles ptu{0, geo::deg_to_rad(tilt_deg)};
  // Three bodies where the thermal camera sees them.
  const View probe{&rig.thermal, geo::camera_pose(vehicle, ptu, rig.thermal_mount), geo::Plane::level(0), nullptr};
  std::vector<sar::test::GroundEllipse> bodies;
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(300, 250), Eigen::Vector2d(500, 350), Eigen::Vector2d(200, 420)}) {
    const geo::GroundHit g = probe.locate(px);
    ASSERT_TRUE(g);
    bodies.push_back({g.point_ned_m.x(), g.point_ned_m.y(), 1.8, 0.5, geo::deg_to_rad(40)});
  }
  const Scene scene = make_scene(rig, vehicle, ptu, bodies);
  const FrameResult r = detector.process(scene.pair);
  ASSERT_TRUE(r) << r.reason;
  ASSERT_EQ(r.candidates.size(), bodies.size());
  for (const auto& body : bodies) {
    double best_m = 1e9;
    const Candidate* match = nullptr;
    for (const auto& c : r.candidates) {
      const double d = std::hypot(c.position_ned_m.x() - body.north_m, c.position_ned_m.y() - body.east_m);
      if (d < best_m) best_m = d, match = &c;
    }
    EXPECT_LT(best_m, 0.1) << "body at " << body.north_m << ", " << body.east_m;
    ASSERT_TRUE(match->colour_px.has_value());
    // Eq. 6: the colour pixel sees the same ground point.
    const View colour{&rig.colour, geo::camera_pose(vehicle, ptu, rig.colour_mount), geo::Plane::level(0), nullptr};
    EXPECT_LT((colour.locate(*match->colour_px).point_ned_m - match->position_ned_m).norm(), 1e-6);
    // Geodetic position agrees with the local one.
    EXPECT_LT((geo::LocalFrame(kOrigin).to_ned(match->position) - match->position_ned_m).norm(), 1e-6);
    EXPECT_TRUE(match->classification.ran);
  }
  EXPECT_GT(r.timings.total_ms, 0.0);
  EXPECT_GE(r.timings.total_ms, r.timings.thermal_ms);
  // Each candidate carries its share of the classification stage, and the shares make up the stage.
  double shares_ms = 0;
  for (const auto& c : r.candidates) {
    EXPECT_GT(c.classification_ms, 0.0);
    EXPECT_GE(c.classification.scans, 1);
    shares_ms += c.classification_ms;
  }
  EXPECT_NEAR(shares_ms, r.timings.classification_ms, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(NadirAndOblique, Geolocation,
                         ::testing::Values(std::make_tuple(30.0, -90.0, 0.0), std::make_tuple(50.0, -90.0, 73.0),
                                           std::make_tuple(40.0, -60.0, 200.0), std::make_tuple(25.0, -45.0, -30.0)));

TEST(Detector, BadFramesGiveAStatusWithAReason) {
  if (!cascades_present()) GTEST_SKIP() << "Kruppa cascades (opencv-data) not installed";
  const CameraRig rig = pal_rig();
  Detector detector(rig, geo::LocalFrame(kOrigin), geo::Plane::level(0), DetectorConfig{});
  FramePair good;
  good.thermal = cv::Mat(576, 768, CV_8UC1, cv::Scalar(80));
  good.colour = cv::Mat(576, 768, CV_8UC3, cv::Scalar(80, 80, 80));
  good.vehicle.position_ned_m = {0, 0, -40};
  good.ptu = {0, geo::deg_to_rad(-90)};
  EXPECT_TRUE(detector.process(good));

  FramePair empty = good;
  empty.thermal = cv::Mat();
  EXPECT_EQ(detector.process(empty).status, FrameStatus::empty_frame);

  FramePair wrong = good;
  wrong.thermal = cv::Mat(576, 768, CV_32FC1, cv::Scalar(0));
  const FrameResult w = detector.process(wrong);
  EXPECT_EQ(w.status, FrameStatus::wrong_type);
  EXPECT_NE(w.reason.find("8-bit"), std::string::npos);

  FramePair small = good;
  small.colour = cv::Mat(480, 640, CV_8UC3);
  const FrameResult s = detector.process(small);
  EXPECT_EQ(s.status, FrameStatus::size_mismatch);
  EXPECT_NE(s.reason.find("640x480"), std::string::npos) << s.reason;

  FramePair nan = good;
  nan.vehicle.attitude.pitch_rad = std::nan("");
  const FrameResult n = detector.process(nan);
  EXPECT_EQ(n.status, FrameStatus::invalid_pose);
  EXPECT_NE(n.reason.find("state.attitude.pitch"), std::string::npos) << n.reason;

  FramePair nan_position = good;
  nan_position.vehicle.position_ned_m.x() = std::nan("");
  EXPECT_EQ(detector.process(nan_position).status, FrameStatus::invalid_pose);
}

const std::filesystem::path kModels = std::filesystem::path(SAR_SOURCE_DIR) / "data" / "models";

// The looser candidate filters the shipped region model was trained behind.
tools::ThermalEvalOptions shipped_filters() {
  tools::ThermalEvalOptions options;
  apply_parameters(thermal_parameters(), tools::read_json_file((kModels / "hit-uav-thermal.json").string()),
                   "hit-uav-thermal.json", options.config);
  return options;
}

// The thermal stage on real drone imagery (HIT-UAV), the hand filters alone at their defaults
// (the ones the simulated missions use); the learned check below is what meets the target.
TEST(ThermalOnHitUav, RecallAndFalseCandidatesAtTheCurrentLevel) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const auto root = sar::test::shared_data_dir() / "hit-uav";
  const tools::ThermalEvalReport r = tools::evaluate_thermal({{root / "images", root / "annotations"}}, {});
  EXPECT_EQ(r.all.images, 462);
  EXPECT_EQ(r.all.persons, 3239);
  // Measured: recall 0.745 (day 0.697, night 0.775) at 25.3 false candidates per image (the cores
  // of bigger warm regions left to a colour check: docs/detection-config.md, "A body on a warm road").
  EXPECT_GE(r.all.recall(), 0.73);
  EXPECT_GE(r.night.recall(), 0.76);
  EXPECT_LE(r.all.false_per_image(), 28.0);
}

// The shipped region model behind the looser filters it was trained with (data/models). On the
// images it was trained on, so this pins the model file, not its generalisation: that is the
// next test's job.
TEST(ThermalOnHitUav, ShippedRegionModelBehindItsFilters) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const auto root = sar::test::shared_data_dir() / "hit-uav";
  tools::ThermalEvalOptions options = shipped_filters();
  options.model = std::make_shared<const RegionModel>(RegionModel::load(kModels / "hit-uav-person.ubj"));
  const tools::ThermalEvalReport r = tools::evaluate_thermal({{root / "images", root / "annotations"}}, options);
  EXPECT_EQ(r.all.persons, 3239);
  // Measured: recall 0.971 (day 0.958, night 0.979) at 1.93 false candidates per image (2.26 by
  // day, 1.67 by night): every person the filters found, on the images it was trained on.
  // The threshold was set for 3 false/img on held-out flights, where one serves both lights: the
  // night images are judged at it too.
  EXPECT_GE(r.all.recall(), 0.965);
  EXPECT_GE(r.day.recall(), 0.95);
  EXPECT_GE(r.night.recall(), 0.975);
  EXPECT_LE(r.all.false_per_image(), 2.3);
  EXPECT_LE(r.day.false_per_image(), 2.8);
  EXPECT_LE(r.night.false_per_image(), 1.95);
}

// Generalisation: a small model trained on half the flights, judged on the other half, must cut
// the false candidates several-fold and keep nearly every person the filters found. Few shallow
// trees: their threshold, set on the training persons, carries to unseen flights. The shipped
// model's threshold is set on held-out folds instead (`sar train thermal`), which a two-way split
// leaves no flights for.
TEST(ThermalOnHitUav, RegionModelHoldsOnFlightsItDidNotSee) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const auto root = sar::test::shared_data_dir() / "hit-uav";
  tools::ThermalEvalOptions options = shipped_filters();
  options.features = true;
  const tools::LabelledRegions set = tools::collect_regions({{root / "images", root / "annotations"}}, options);
  // Half the flights (by altitude: 60, 80, ... m train, 70, 90, ... m test), whole flights each.
  auto trains = [&](const tools::LabelledRegions::Region& g) {
    return static_cast<int>(set.images[g.image].name.altitude_m) / 10 % 2 == 0;
  };
  cv::Mat rows;
  std::vector<int> person;
  for (std::size_t k = 0; k < set.regions.size(); ++k) {
    const auto& g = set.regions[k];
    if (set.feature_row[k] < 0 || !trains(g) || (g.persons.empty() && g.dont_care)) continue;
    rows.push_back(set.features.row(set.feature_row[k]));
    person.push_back(g.persons.empty() ? 0 : 1);
  }
  RegionModel::TrainOptions train;
  train.trees = 60;
  train.max_depth = 3;
  train.learning_rate = 0.3;
  train.keep_person_fraction = 0.98;
  const RegionModel model = RegionModel::train(rows, person, train);
  auto on_test = [&](bool with_model) {
    // The test flights' images and their regions only, re-indexed.
    tools::LabelledRegions test;
    std::vector<int> new_index(set.images.size(), -1);
    for (std::size_t i = 0; i < set.images.size(); ++i)
      if (static_cast<int>(set.images[i].name.altitude_m) / 10 % 2 != 0) {
        new_index[i] = static_cast<int>(test.images.size());
        test.images.push_back(set.images[i]);
      }
    for (std::size_t k = 0; k < set.regions.size(); ++k)
      if (!trains(set.regions[k])) {
        test.regions.push_back(set.regions[k]);
        test.regions.back().image = new_index[static_cast<std::size_t>(set.regions[k].image)];
        test.feature_row.push_back(set.feature_row[k]);
      }
    return tools::report_regions(test, [&](std::size_t k) {
      const RejectReason filters = test.regions[k].region.rejected;
      if (!with_model || test.feature_row[k] < 0) return filters;
      return model.score(set.features.row(test.feature_row[k])) >= model.threshold(false) ? RejectReason::none
                                                                                      : RejectReason::not_person_like;
    });
  };
  const tools::ThermalEvalReport filters = on_test(false), checked = on_test(true);
  // Measured: filters 0.971 at 248 false per image -> with the model 0.933 at 31.0 (OpenCV's boosted
  // trees, 40 of depth 2 keeping 0.995: 0.942 at 41.9).
  const std::string figures = "filters " + std::to_string(filters.all.recall()) + " at " +
                              std::to_string(filters.all.false_per_image()) + " false/img, with the model " +
                              std::to_string(checked.all.recall()) + " at " + std::to_string(checked.all.false_per_image());
  EXPECT_LE(checked.all.false_per_image(), filters.all.false_per_image() / 3.0) << figures;
  EXPECT_GE(checked.all.recall(), filters.all.recall() - 0.05) << figures;
}

}  // namespace
}  // namespace sar::detection
