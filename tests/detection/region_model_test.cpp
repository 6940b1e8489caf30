#include <sar/detection/region_model.hpp>
#include <sar/detection/thermal.hpp>
#include <sar/geo/error.hpp>

#include "synthetic.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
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
  c.max_grow_fraction = c.grow_fraction;  // as a model's filters (data/models): regions as grown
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
  options.trees = 30;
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

// The patches are area means of the pixels under each cell, read from the frame's running sums:
// on stripes one pixel wide (0 and 200 grey) every cell wider than a few pixels is about 100,
// exactly so when it spans whole pairs, where a point sample would be 0 or 200; past the frame's
// edge the edge pixels go on. The wide patch (8 x 8 cells over 4 m) follows the 18 scalars.
TEST(RegionFeatures, PatchesAreAreaMeansAndTheEdgePixelsGoOnPastTheFrame) {
  cv::Mat stripes(256, 320, CV_8U);
  for (int x = 0; x < stripes.cols; ++x) stripes.col(x).setTo(x % 2 ? 200 : 0);
  ThermalResult frame;
  frame.threshold = 10;
  geo::VehiclePose v;
  v.position_ned_m = {0, 0, -30};
  const View view{&kSmall, geo::camera_pose(v, {0, geo::deg_to_rad(-90)}, {}), geo::Plane::level(0), nullptr};
  auto wide_patch = [&](const cv::Mat& image, double x_px, double gsd_m_per_px, double y_px = 128) {
    ThermalRegion r;
    r.centre_px = {x_px, y_px};
    r.gsd_m_per_px = gsd_m_per_px;
    r.peak_contrast = 50;
    r.bbox_px = cv::Rect(static_cast<int>(x_px) - 2, static_cast<int>(y_px) - 2, 5, 5);
    const cv::Mat row = RegionFeatures(image).row(r, view, frame);
    // Back to grey levels: (grey - background) / contrast, the background the patch's border median.
    return row.colRange(18, 18 + 64).clone();
  };
  // 0.05 m/px: cells of 0.5 m are 10 px, five pairs each; the background is 100, every cell 0.
  EXPECT_LT(cv::norm(wide_patch(stripes, 160.5, 0.05), cv::NORM_INF), 1e-5);
  // 0.0731 m/px: cells of 6.84 px hold 3.42 pairs. A part-pair off the whole ones moves a cell's
  // mean, and the background's, by at most 100 grey px / 6.84 px; a point sample would be 2 off.
  EXPECT_LT(cv::norm(wide_patch(stripes, 160.3, 0.0731), cv::NORM_INF), 2 * 100.0 / 6.84 / 50.0);
  // Cells smaller than a pixel (1 m/px: 0.5 px cells) are bilinear, not blocky: on a ramp of one
  // grey per pixel the cells of a row climb half a grey each (in units of a contrast of 1).
  cv::Mat ramp(256, 320, CV_8U);
  for (int x = 0; x < ramp.cols; ++x) ramp.col(x).setTo(std::min(x, 255));
  const cv::Mat fine = [&] {
    ThermalRegion r;
    r.centre_px = {100.3, 128};
    r.gsd_m_per_px = 1.0;
    r.peak_contrast = 1;
    r.bbox_px = cv::Rect(99, 127, 3, 3);
    return RegionFeatures(ramp).row(r, view, frame).colRange(18, 18 + 64).clone();
  }();
  for (int l = 0; l < 8; ++l)
    for (int k = 1; k < 8; ++k)
      EXPECT_NEAR(fine.at<float>(0, l * 8 + k) - fine.at<float>(0, l * 8 + k - 1), 0.5, 1e-5)
          << l << "," << k;
  // A frame bright (200) on its left half, dark on its right. At the left edge the cells past the
  // frame are as bright as its edge column, like the rest: all at the background. (Dark past the
  // edge, as zeros would be, the outer cells would be -2, the clamp's floor.)
  cv::Mat halves(256, 320, CV_8U, cv::Scalar(0));
  halves.colRange(0, 160).setTo(200);
  const cv::Mat at_edge = wide_patch(halves, 1.0, 0.05);  // 4 m = 80 px: 38.5 px past the frame
  for (int l = 0; l < 8; ++l)
    for (int k = 0; k < 8; ++k) EXPECT_FLOAT_EQ(at_edge.at<float>(0, l * 8 + k), 0.0f) << l << "," << k;
  // In the corners, half the patch past two edges: a bright block in the corner, the patch over it
  // and beyond, every cell as bright as the block (the edge rows, columns and corner pixel go on).
  cv::Mat corners(256, 320, CV_8U, cv::Scalar(0));
  corners(cv::Rect(0, 0, 41, 41)).setTo(200);      // the patch at (0.5, 0.5) spans -39..41
  corners(cv::Rect(279, 215, 41, 41)).setTo(200);  // at (318.5, 254.5): 279..359, 215..295
  for (const cv::Mat& patch : {wide_patch(corners, 0.5, 0.05, 0.5), wide_patch(corners, 318.5, 0.05, 254.5)})
    for (int c = 0; c < 64; ++c) EXPECT_FLOAT_EQ(patch.at<float>(0, c), 0.0f) << c;
  // Centred on the boundary: four columns of cells bright, four dark, none astride; the border's
  // median is bright (14 of 28 each, the upper middle taken), so the dark ones are -4, clamped -2.
  const cv::Mat across = wide_patch(halves, 159.5, 0.05);
  for (int l = 0; l < 8; ++l)
    for (int k = 0; k < 8; ++k)
      EXPECT_FLOAT_EQ(across.at<float>(0, l * 8 + k), k < 4 ? 0.0f : -2.0f) << l << "," << k;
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

// A weaker region within kSameBodyRadius_m of a stronger kept one is the same body; one beside
// only a dropped one is not (a chain of weaker regions does not eat the frame), and the ground
// distance uses the regions' own ground sampling distance.
TEST(RegionModel, AWeakerRegionBesideAStrongerOneIsTheSameBody) {
  auto at = [](double x_px, double y_px, double gsd_m_per_px) {
    ThermalRegion r;
    r.centre_px = {x_px, y_px};
    r.gsd_m_per_px = gsd_m_per_px;
    return r;
  };
  const ThermalRegion strong = at(100, 100, 0.1), beside = at(103, 100, 0.1), chained = at(107, 100, 0.1),
                      apart = at(100, 110, 0.1), coarse = at(200, 104, 0.2),
                      coarse_strong = at(200, 100, 0.2);
  const std::vector<const ThermalRegion*> regions = {&beside, &strong, &chained,
                                                     &apart,  &coarse, &coarse_strong};
  const std::vector<bool> second = beside_stronger(regions, {1.0, 2.0, 0.5, 1.5, 0.1, 0.2});
  // 0.3 m from the strongest; 0.4 m from a dropped one only; 1 m off; 4 px, but 0.8 m at 0.2 m/px.
  EXPECT_EQ(second, (std::vector<bool>{true, false, false, false, false, false}));
  const ThermalRegion fine = at(200, 104, 0.1), fine_strong = at(200, 100, 0.1);
  EXPECT_EQ(beside_stronger({&fine, &fine_strong}, {0.1, 0.2}), (std::vector<bool>{true, false}));
  EXPECT_THROW((void)beside_stronger(regions, {1.0}), std::logic_error);
}

TEST(RegionModel, SavedModelScoresAlikeAndBadFilesNameThemselves) {
  ThermalDetector filters(loose(), ThermalEncoding::gray8);
  filters.set_frame_statistics(true);  // training features, as a detector with a model computes them
  const Labelled train = scenes(8, 3, filters);
  RegionModel::TrainOptions options;
  options.trees = 10;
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
  two.save(dir / "m.ubj");
  const RegionModel back = RegionModel::load(dir / "m.ubj");
  EXPECT_DOUBLE_EQ(back.threshold(false), model.threshold(false) + 0.25);
  EXPECT_DOUBLE_EQ(back.threshold(true), model.threshold(false) - 0.5);
  for (int r = 0; r < train.features.rows; ++r)
    EXPECT_DOUBLE_EQ(back.score(train.features.row(r)), model.score(train.features.row(r)));
  // Saved again, the same bytes: `sar train thermal`'s reproduction of the shipped file rests on it.
  back.save(dir / "again.ubj");
  const std::string bytes = sar::test::read_text(dir / "m.ubj");
  EXPECT_EQ(sar::test::read_text(dir / "again.ubj"), bytes);

  auto message = [](const std::filesystem::path& f) {
    try {
      (void)RegionModel::load(f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto says = [&](const std::filesystem::path& f, const std::string& what) {
    const std::string m = message(f);
    EXPECT_NE(m.find(f.string()), std::string::npos) << f << ": " << m;
    EXPECT_NE(m.find(what), std::string::npos) << f << ": " << m;
  };
  says(dir / "missing.ubj", "missing.ubj: region model not found");
  std::ofstream(dir / "garbage.ubj") << "this is not a model: [\n";
  says(dir / "garbage.ubj", "not XGBoost's binary JSON");
  std::ofstream(dir / "half.ubj", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  says(dir / "half.ubj", "not XGBoost's binary JSON");
  {
    // A model of an older build (OpenCV's own boosted trees in a FileStorage file).
    cv::FileStorage fs((dir / "old.yml").string(), cv::FileStorage::WRITE);
    fs << "sar_region_model"
       << "{"
       << "feature_count" << region_feature_count() << "threshold" << 0.0 << "}";
  }
  says(dir / "old.yml", "older build: train it again with `sar train thermal`");
  // XGBoost's own reader trusts the bytes (cut short or altered, copies crashed it): each altered
  // copy (written back by nlohmann-json) is refused before XGBoost reads it, naming what is wrong.
  const nlohmann::json saved = nlohmann::json::from_ubjson(bytes);
  int altered_count = 0;
  auto altered = [&](const std::function<void(nlohmann::json&)>& change) {
    nlohmann::json j = saved;
    change(j);
    const auto file = dir / ("altered-" + std::to_string(altered_count++) + ".ubj");
    const std::vector<std::uint8_t> out = nlohmann::json::to_ubjson(j);
    std::ofstream(file, std::ios::binary)
        .write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
    return file;
  };
  auto attributes = [](nlohmann::json& j) -> nlohmann::json& { return j["learner"]["attributes"]; };
  auto tree0 = [](nlohmann::json& j) -> nlohmann::json& {
    return j["learner"]["gradient_booster"]["model"]["trees"][0];
  };
  says(altered([&](nlohmann::json& j) { attributes(j)["sar_feature_count"] = "3"; }),
       "trained on 3 features");
  says(altered([&](nlohmann::json& j) { attributes(j).erase("sar_threshold_night"); }),
       "no sar_threshold_night in it");
  says(altered([&](nlohmann::json& j) { attributes(j)["sar_threshold_day"] = "nan"; }),
       "sar_threshold_day 'nan' is not a finite number");
  says(altered([&](nlohmann::json& j) {
         tree0(j)["split_conditions"][0] = tree0(j)["split_conditions"][0].get<double>() + 0.5;
       }),
       "sar_checksum does not match what it holds: the file is damaged");
  says(altered([&](nlohmann::json& j) { tree0(j)["left_children"][0] = 0; }),
       "tree 0: node 0: its children are not two later nodes");
  ASSERT_NE(
      saved.at("learner").at("gradient_booster").at("model").at("trees").at(0).at("left_children").at(0), -1)
      << "the root splits";
  says(altered([&](nlohmann::json& j) { tree0(j)["split_indices"][0] = 100000; }),
       "tree 0: node 0: it splits on no feature");
  says(altered([&](nlohmann::json& j) { tree0(j)["split_indices"][0] = 1.5; }),
       "tree 0: an index is not an integer");
  says(altered([&](nlohmann::json& j) { tree0(j)["id"] = 1; }), "tree 0: its id is not its place");
  says(altered([&](nlohmann::json& j) { j["learner"]["gradient_booster"]["model"]["tree_info"][0] = 5; }),
       "tree_info is not one 0 per tree");
  says(altered([&](nlohmann::json& j) {  // a node no other node names as its child, "under" the root
         nlohmann::json& t = tree0(j);
         for (const char* key : {"split_indices", "split_conditions", "default_left", "base_weights",
                                 "loss_changes", "sum_hessian", "split_type"})
           t[key].push_back(t[key].back());
         t["left_children"].push_back(-1);
         t["right_children"].push_back(-1);
         t["parents"].push_back(0);
         t["tree_param"]["num_nodes"] = std::to_string(t["parents"].size());
       }),
       "its parent is not an earlier node naming it as a child");
  says(altered([&](nlohmann::json& j) { tree0(j)["categories_nodes"] = {0}; }), "tree 0: categorical splits");
  says(altered([&](nlohmann::json& j) {
         j["learner"]["attribute"] = j["learner"]["attributes"];
         j["learner"].erase("attributes");
       }),
       "not XGBoost's tree model");
  says(altered([&](nlohmann::json& j) { tree0(j)["parents"].erase(tree0(j)["parents"].size() - 1); }),
       "tree 0: parents does not hold num_nodes entries");
  says(altered([&](nlohmann::json& j) { tree0(j)["tree_param"]["num_nodes"] = "-7"; }),
       "tree 0: num_nodes is not a count");
  says(altered([&](nlohmann::json& j) {
         j["learner"]["gradient_booster"]["model"]["trees"] = nlohmann::json::array();
       }),
       "the tree count and the trees disagree");
  says(altered([&](nlohmann::json& j) { j["learner"]["objective"]["name"] = "reg:squarederror"; }),
       "not boosted trees with one logistic score");
  std::ofstream(dir / "deep.ubj", std::ios::binary) << std::string(100000, '[');
  says(dir / "deep.ubj", "nested deeper than 16 levels");
  // An array of 2^62 nulls in 14 bytes (a typed array whose values take no bytes): refused at once.
  std::ofstream(dir / "nulls.ubj", std::ios::binary) << std::string("[$Z#L\x40\0\0\0\0\0\0\0]", 14);
  says(dir / "nulls.ubj", "claiming more values than the file holds");
  std::ofstream(dir / "huge.ubj").close();
  std::filesystem::resize_file(dir / "huge.ubj", std::uintmax_t{100} << 20);  // sparse: no disk used
  says(dir / "huge.ubj", "a region model is at most 64 MiB");
  std::ofstream(dir / "old.yml.gz", std::ios::binary) << std::string("\x1f\x8b\x08\0\0\0\0\0", 8);
  says(dir / "old.yml.gz", "older build");
  std::filesystem::remove_all(dir);

  EXPECT_THROW((void)RegionModel::train(train.features, std::vector<int>(train.person.size(), 1), options),
               InputError);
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
  options.trees = 10;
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
