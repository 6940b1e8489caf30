#include <sar/detection/region_model.hpp>
#include <sar/detection/thermal.hpp>
#include <sar/geo/error.hpp>

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

namespace sar::detection {
namespace {

using sar::test::GroundEllipse;

const geo::Camera kSmall(geo::CameraIntrinsics::from_hfov(320, 256, geo::deg_to_rad(50)));

// Loose filters, as a model expects: both kinds of object below pass them.
ThermalConfig loose() {
  ThermalConfig c;
  c.max_ring_warm_fraction = 1.0;
  c.min_axis_ratio = 0.1;
  return c;
}

struct Labelled {
  cv::Mat features;
  std::vector<int> person;
  int persons = 0, rings = 0;  // objects placed
  int persons_kept = 0, rings_kept = 0;  // objects the filters kept
};

// Scenes of lying persons (uniform warm ellipses) and warm rings of the same outer size with a
// cold core (a tyre, a manhole rim): size, shape and isolation cannot tell them apart, the patch can.
Labelled scenes(int count, unsigned seed, const ThermalDetector& detector) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), alt(28.0, 45.0), heading(0.0, M_PI);
  Labelled out;
  std::vector<cv::Mat> rows;
  for (int s = 0; s < count; ++s) {
    geo::VehiclePose v;
    const double altitude_m = alt(rng);
    v.position_ned_m = {0, 0, -altitude_m};
    const View view{&kSmall, geo::camera_pose(v, {0, geo::deg_to_rad(-90)}, {}), geo::Plane::level(0), nullptr};
    const double half_m = 0.55 * altitude_m * std::tan(geo::deg_to_rad(25)) * 256.0 / 320.0;
    std::vector<GroundEllipse> scene;
    std::vector<std::pair<Eigen::Vector2d, int>> truth;
    for (int k = 0; k < 4; ++k) {  // a 2 x 2 grid of cells, jittered: objects never touch
      const double n = (k / 2 ? 0.5 : -0.5) * half_m + 0.2 * half_m * u(rng);
      const double e = (k % 2 ? 0.5 : -0.5) * half_m * 1.25 + 0.2 * half_m * u(rng);
      const bool person = (k + s) % 2 == 0;
      if (person) {
        scene.push_back({n, e, 1.8, 0.55, heading(rng), 34.0});
        ++out.persons;
      } else {
        scene.push_back({n, e, 1.4, 1.1, heading(rng), 34.0});
        scene.push_back({n, e, 0.8, 0.6, scene.back().heading_rad, 15.0});  // the cold core
        ++out.rings;
      }
      truth.push_back({{n, e}, person ? 1 : 0});
    }
    const cv::Mat grey = sar::test::to_gray8(sar::test::render_thermal_ck(view, scene), 2.0, seed * 1000 + s);
    const ThermalResult r = detector.detect(grey, view);
    for (int i = 0; i < static_cast<int>(r.regions.size()); ++i) {
      const ThermalRegion& region = r.regions[i];
      if (region.rejected != RejectReason::none && !region.model_scored) continue;
      const auto hit = view.locate(region.centre_px);
      for (const auto& [at, person] : truth)
        if (hit && (hit.point_ned_m.head<2>() - at).norm() < 0.6) {
          rows.push_back(region_features(grey, region, view, r));
          out.person.push_back(person);
          if (region.rejected == RejectReason::none) ++(person ? out.persons_kept : out.rings_kept);
        }
    }
  }
  cv::vconcat(rows, out.features);
  return out;
}

TEST(RegionModel, LearnsWhatTheFiltersCannotTellApartAndHoldsOnNewScenes) {
  ThermalDetector filters(loose(), ThermalEncoding::gray8);
  filters.set_frame_statistics(true);  // training features, as a detector with a model computes them
  const Labelled train = scenes(24, 1, filters);
  ASSERT_EQ(train.features.cols, region_feature_count());
  // The filters alone keep nearly every ring: this is the model's work, not theirs.
  EXPECT_GE(train.rings_kept, 0.8 * train.rings);
  EXPECT_GE(train.persons_kept, 0.9 * train.persons);
  for (int r = 0; r < train.features.rows; ++r)
    for (int c = 0; c < train.features.cols; ++c) ASSERT_TRUE(std::isfinite(train.features.at<float>(r, c)));

  RegionModel::TrainOptions options;
  options.weak_count = 30;
  options.max_depth = 3;
  options.keep_person_fraction = 0.95;
  auto model = std::make_shared<const RegionModel>(RegionModel::train(train.features, train.person, options));

  ThermalDetector checked(loose(), ThermalEncoding::gray8);
  checked.set_region_model(model);
  const Labelled test = scenes(16, 2, checked);  // other scenes, other altitudes and headings
  EXPECT_GE(test.persons_kept, 0.85 * test.persons) << test.persons_kept << " of " << test.persons;
  EXPECT_LE(test.rings_kept, 0.1 * test.rings) << test.rings_kept << " of " << test.rings;
}

// The radial profile closes the row: ..., the centre's mean over the second ring's (0.4-0.6 m),
// the centre's maximum over the hottest pixel outside it (region_model.cpp).
TEST(RegionFeatures, TheProfileTellsAWarmCoreFromAWarmRimAndTheHottestFromANeighbour) {
  ThermalDetector detector(loose(), ThermalEncoding::gray8);
  detector.set_frame_statistics(true);
  geo::VehiclePose v;
  v.position_ned_m = {0, 0, -30};
  const View view{&kSmall, geo::camera_pose(v, {0, geo::deg_to_rad(-90)}, {}), geo::Plane::level(0), nullptr};
  // The features of the region found nearest the ground origin.
  auto at_origin = [&](const std::vector<sar::test::GroundEllipse>& scene) {
    const cv::Mat grey = sar::test::to_gray8(sar::test::render_thermal_ck(view, scene), 1.0, 7);
    const ThermalResult r = detector.detect(grey, view);
    double best = 1e9;
    cv::Mat row;
    for (const ThermalRegion& region : r.regions) {
      const auto hit = view.locate(region.centre_px);
      if (hit && hit.point_ned_m.head<2>().norm() < best) {
        best = hit.point_ned_m.head<2>().norm();
        row = region_features(grey, region, view, r);
      }
    }
    EXPECT_LT(best, 0.3) << "no region at the origin";
    return row;
  };
  const int n = region_feature_count();
  auto centre_over_second_ring = [&](const cv::Mat& row) { return row.empty() ? 0.0f : row.at<float>(0, n - 2); };
  auto centre_over_outside = [&](const cv::Mat& row) { return row.empty() ? 0.0f : row.at<float>(0, n - 1); };

  const sar::test::GroundEllipse person{0, 0, 1.8, 0.55, 0.0, 34.0};
  const cv::Mat alone = at_origin({person});
  // A hotter object 1.5 m to the side (a car's engine, a fire), well inside the profile's 4 m.
  const cv::Mat beside_hotter = at_origin({person, {0, 1.5, 0.5, 0.5, 0.0, 45.0}});
  // A warm rim round a cold core, of a person's outer size.
  const cv::Mat rim = at_origin({{0, 0, 1.4, 1.1, 0.0, 34.0}, {0, 0, 0.8, 0.6, 0.0, 15.0}});
  ASSERT_FALSE(alone.empty() || beside_hotter.empty() || rim.empty());

  EXPECT_GT(centre_over_outside(alone), -0.15);  // nothing around is hotter than the person
  EXPECT_LT(centre_over_outside(beside_hotter), -0.3);
  EXPECT_GT(centre_over_second_ring(alone), 0.3);  // warm at the centre, cooler 0.5 m out
  EXPECT_LT(centre_over_second_ring(rim), 0.0);    // cold at the centre, warm 0.5 m out
}

// A region cut by the frame's edge reaches the model (the model's filters keep border regions),
// which is told so: the scalars end with "touches the border" and the distance to it in metres,
// up to 32 px (region_model.cpp).
TEST(RegionFeatures, ARegionAtTheFramesEdgeSaysSo) {
  geo::VehiclePose v;
  v.position_ned_m = {0, 0, -30};
  const View view{&kSmall, geo::camera_pose(v, {0, geo::deg_to_rad(-90)}, {}), geo::Plane::level(0), nullptr};
  const int touches_index = 16, edge_m_index = 17;  // the last two of the 18 scalars
  const double gsd_m_per_px = *view.gsd_m_per_px({160, 128});
  const double east_edge_m = 160 * gsd_m_per_px, north_edge_m = 128 * gsd_m_per_px;
  // Persons at the centre, across the east edge, across the north edge, and 2 m inside the east one.
  const std::vector<sar::test::GroundEllipse> scene = {{0, 0, 1.8, 0.55, 0.0, 34.0},
                                                       {0, east_edge_m, 1.8, 0.55, M_PI / 2, 34.0},
                                                       {north_edge_m, 6, 1.8, 0.55, 0.0, 34.0},
                                                       {-6, east_edge_m - 2.0, 1.8, 0.55, 0.0, 34.0}};
  const cv::Mat grey = sar::test::to_gray8(sar::test::render_thermal_ck(view, scene), 1.0, 11);
  for (const bool reject_border : {false, true}) {
    ThermalConfig config = loose();
    config.reject_border = reject_border;
    ThermalDetector detector(config, ThermalEncoding::gray8);
    detector.set_frame_statistics(true);
    const ThermalResult r = detector.detect(grey, view);
    auto region_near = [&](double n, double e) -> const ThermalRegion* {
      for (const ThermalRegion& region : r.regions) {
        const auto hit = view.locate(region.centre_px);
        if (hit && (hit.point_ned_m.head<2>() - Eigen::Vector2d(n, e)).norm() < 1.0) return &region;
      }
      return nullptr;
    };
    const ThermalRegion *centre = region_near(0, 0), *east = region_near(0, east_edge_m - 0.45),
                        *north = region_near(north_edge_m - 0.45, 6), *inside = region_near(-6, east_edge_m - 2.0);
    ASSERT_TRUE(centre && east && north && inside);
    if (reject_border) {  // the default filters: the same regions are dropped at the border
      EXPECT_EQ(east->rejected, RejectReason::border);
      EXPECT_EQ(north->rejected, RejectReason::border);
      EXPECT_EQ(inside->rejected, RejectReason::none);
      continue;
    }
    for (const ThermalRegion* cut : {east, north}) {
      ASSERT_EQ(cut->rejected, RejectReason::none);
      const cv::Mat f = region_features(grey, *cut, view, r);
      EXPECT_EQ(f.at<float>(0, touches_index), 1.0f);
      EXPECT_EQ(f.at<float>(0, edge_m_index), 0.0f);
    }
    const cv::Mat in = region_features(grey, *inside, view, r), mid = region_features(grey, *centre, view, r);
    EXPECT_EQ(in.at<float>(0, touches_index), 0.0f);
    // Its box's gap to the east edge, in pixels at its GSD.
    const int gap_px = 320 - (inside->bbox_px.x + inside->bbox_px.width);
    ASSERT_GT(gap_px, 5);
    ASSERT_LT(gap_px, 32);
    EXPECT_FLOAT_EQ(in.at<float>(0, edge_m_index), static_cast<float>(gap_px * inside->gsd_m_per_px));
    EXPECT_EQ(mid.at<float>(0, touches_index), 0.0f);
    EXPECT_FLOAT_EQ(mid.at<float>(0, edge_m_index), static_cast<float>(32 * centre->gsd_m_per_px));  // no farther
  }
}

TEST(RegionModel, SavedModelScoresAlikeAndBadFilesNameThemselves) {
  ThermalDetector filters(loose(), ThermalEncoding::gray8);
  filters.set_frame_statistics(true);  // training features, as a detector with a model computes them
  const Labelled train = scenes(8, 3, filters);
  RegionModel::TrainOptions options;
  options.weak_count = 10;
  options.max_depth = 3;
  const RegionModel model = RegionModel::train(train.features, train.person, options);
  // The threshold keeps the requested share of the training persons.
  int kept = 0, persons = 0;
  for (int r = 0; r < train.features.rows; ++r)
    if (train.person[r]) {
      ++persons;
      kept += model.score(train.features.row(r)) >= model.threshold(false);
    }
  EXPECT_GE(kept, 0.97 * persons - 1);

  EXPECT_EQ(model.threshold(true), model.threshold(false));  // trained: one threshold for both

  const auto dir = std::filesystem::temp_directory_path() / ("sar-region-model-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  RegionModel two = model;
  two.set_thresholds(model.threshold(false) + 0.25, model.threshold(false) - 0.5);
  two.save(dir / "m.yml.gz");
  const RegionModel back = RegionModel::load(dir / "m.yml.gz");
  EXPECT_DOUBLE_EQ(back.threshold(false), model.threshold(false) + 0.25);
  EXPECT_DOUBLE_EQ(back.threshold(true), model.threshold(false) - 0.5);
  for (int r = 0; r < train.features.rows; ++r)
    EXPECT_NEAR(back.score(train.features.row(r)), model.score(train.features.row(r)), 1e-5);

  auto message = [](const std::filesystem::path& f) {
    try {
      (void)RegionModel::load(f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir / "missing.yml").find("missing.yml: region model not found"), std::string::npos);
  std::ofstream(dir / "garbage.yml") << "this is not YAML: [\n";
  EXPECT_NE(message(dir / "garbage.yml").find("garbage.yml"), std::string::npos);
  {
    cv::FileStorage fs((dir / "other.yml").string(), cv::FileStorage::WRITE);
    fs << "sar_region_model" << "{" << "feature_count" << 3 << "threshold" << 0.0 << "}";
  }
  EXPECT_NE(message(dir / "other.yml").find("trained on 3 features"), std::string::npos) << message(dir / "other.yml");
  {
    // A file from before the night threshold (this model saved as text, that line taken out): its
    // one threshold serves by night too.
    two.save(dir / "m.yml");
    std::ifstream in(dir / "m.yml");
    std::ofstream out(dir / "one.yml");
    int dropped = 0;
    for (std::string line; std::getline(in, line);)
      if (line.find("threshold_night") == std::string::npos) out << line << '\n';
      else ++dropped;
    ASSERT_EQ(dropped, 1);
  }
  const RegionModel one = RegionModel::load(dir / "one.yml");
  EXPECT_DOUBLE_EQ(one.threshold(false), model.threshold(false) + 0.25);
  EXPECT_DOUBLE_EQ(one.threshold(true), model.threshold(false) + 0.25);
  EXPECT_NEAR(one.score(train.features.row(0)), model.score(train.features.row(0)), 1e-5);
  {
    cv::FileStorage fs((dir / "nothreshold.yml").string(), cv::FileStorage::WRITE);
    fs << "sar_region_model" << "{" << "feature_count" << region_feature_count() << "}";
  }
  EXPECT_NE(message(dir / "nothreshold.yml").find("nothreshold.yml: no threshold"), std::string::npos)
      << message(dir / "nothreshold.yml");
  std::filesystem::remove_all(dir);

  EXPECT_THROW((void)RegionModel::train(train.features, std::vector<int>(train.person.size(), 1), options), InputError);
  ThermalDetector radiometric({}, ThermalEncoding::radiometric16);
  EXPECT_THROW(radiometric.set_region_model(std::make_shared<const RegionModel>(model)), InputError);
}

// The detector applies the model's night threshold when its config says the flight is at night
// (ThermalConfig::night), its day threshold otherwise: here one passes every scored region and
// the other none.
TEST(RegionModel, ANightFlightUsesTheNightThreshold) {
  ThermalDetector filters(loose(), ThermalEncoding::gray8);
  filters.set_frame_statistics(true);
  const Labelled train = scenes(8, 3, filters);
  RegionModel::TrainOptions options;
  options.weak_count = 10;
  options.max_depth = 2;
  RegionModel model = RegionModel::train(train.features, train.person, options);
  model.set_thresholds(1e9, -1e9);
  const auto shared = std::make_shared<const RegionModel>(model);
  auto kept_with = [&](bool night) {
    ThermalConfig c = loose();
    c.night = night;
    ThermalDetector d(c, ThermalEncoding::gray8);
    d.set_region_model(shared);
    const Labelled seen = scenes(4, 9, d);
    return std::pair{seen.persons_kept + seen.rings_kept, static_cast<int>(seen.person.size())};
  };
  const auto [day_kept, day_scored] = kept_with(false);
  const auto [night_kept, night_scored] = kept_with(true);
  EXPECT_GT(day_scored, 8);
  EXPECT_EQ(day_kept, 0);
  EXPECT_EQ(night_scored, day_scored);  // the same regions reach the model either way
  EXPECT_EQ(night_kept, night_scored);
}

}  // namespace
}  // namespace sar::detection
