#include <sar/geo/error.hpp>
#include <sar/geo/ground.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace sar::geo {
namespace {

Ray ray_from(Eigen::Vector3d origin, Eigen::Vector3d direction) { return Ray{origin, direction.normalized()}; }

// A plane rising to the east: up = 0.2 * east + 3 (height in metres).
constexpr double kSlope = 0.2, kOffset_m = 3.0;

TerrainGrid sloped_grid() {
  const int rows = 41, cols = 41;
  const double spacing_m = 5.0;
  const Eigen::Vector2d sw(-100, -100);
  std::vector<double> up;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) up.push_back(kSlope * (sw.y() + c * spacing_m) + kOffset_m);
  return TerrainGrid(sw, spacing_m, rows, cols, up);
}

Plane sloped_plane() {
  // down = -(0.2 e + 3), i.e. down + 0.2 e + 3 = 0: normal (0, 0.2, 1) through (0, 0, -3).
  return Plane{Eigen::Vector3d(0, 0, -kOffset_m), Eigen::Vector3d(0, kSlope, 1).normalized()};
}

TEST(Plane, NadirRayMeetsTheLevelGroundBelow) {
  const GroundHit hit = intersect_plane(ray_from({5, 7, -50}, {0, 0, 1}), Plane::level(0));
  ASSERT_TRUE(hit) << hit.reason;
  EXPECT_LT((hit.point_ned_m - Eigen::Vector3d(5, 7, 0)).norm(), 1e-12);
  EXPECT_NEAR(hit.range_m, 50.0, 1e-12);
}

TEST(Plane, ObliqueRayFollowsEq4) {
  // 45 deg down towards north-east from 50 m: ground 50 m away horizontally.
  const GroundHit hit = intersect_plane(ray_from({0, 0, -50}, {1, 1, std::sqrt(2.0)}), Plane::level(0));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit.point_ned_m.x(), 50 / std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(hit.point_ned_m.y(), 50 / std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(hit.range_m, 50 * std::sqrt(2.0), 1e-9);
}

TEST(Plane, SkyRayNeverMeetsTheGround) {
  const GroundHit up = intersect_plane(ray_from({0, 0, -50}, {1, 0, -0.1}), Plane::level(0));
  EXPECT_EQ(up.status, GroundStatus::away);
  EXPECT_NE(up.reason.find("away from the ground"), std::string::npos);
  const GroundHit level = intersect_plane(ray_from({0, 0, -50}, {1, 0, 0}), Plane::level(0));
  EXPECT_EQ(level.status, GroundStatus::parallel);
  const GroundHit far = intersect_plane(ray_from({0, 0, -50}, {1, 0, 0.001}), Plane::level(0), 1000.0);
  EXPECT_EQ(far.status, GroundStatus::beyond_range);
  const GroundHit nan = intersect_plane(ray_from({0, std::nan(""), -50}, {0, 0, 1}), Plane::level(0));
  EXPECT_EQ(nan.status, GroundStatus::invalid_input);
  EXPECT_FALSE(nan);
}

TEST(Terrain, BilinearHeightsAndBounds) {
  const TerrainGrid grid = sloped_grid();
  EXPECT_NEAR(grid.height_up_m(0, 0), kOffset_m, 1e-12);
  EXPECT_NEAR(grid.height_up_m(12.3, 47.1), kSlope * 47.1 + kOffset_m, 1e-9);
  EXPECT_TRUE(std::isnan(grid.height_up_m(101, 0)));
  EXPECT_TRUE(grid.contains(100, 100));
}

TEST(Terrain, SlopedGridMatchesTheAnalyticPlane) {
  const TerrainGrid grid = sloped_grid();
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 1, 1.5),
                                     Eigen::Vector3d(0, -1, 1.2), Eigen::Vector3d(0.7, 0.3, 1.0),
                                     Eigen::Vector3d(-0.5, -0.5, 0.8)}) {
    const Ray ray = ray_from({3, -4, -60}, dir);
    const GroundHit on_grid = intersect_terrain(ray, grid);
    const GroundHit on_plane = intersect_plane(ray, sloped_plane());
    ASSERT_TRUE(on_grid) << on_grid.reason;
    ASSERT_TRUE(on_plane) << on_plane.reason;
    EXPECT_LT((on_grid.point_ned_m - on_plane.point_ned_m).norm(), 1e-5) << dir.transpose();
    // The found point lies on the terrain surface.
    EXPECT_NEAR(-on_grid.point_ned_m.z(), grid.height_up_m(on_grid.point_ned_m.x(), on_grid.point_ned_m.y()), 1e-5);
  }
}

TEST(Terrain, FindsTheFirstHillNotTheGroundBehindIt) {
  // Level ground at 0 with a 20 m wall-like ridge along east = 50..55.
  const int rows = 21, cols = 41;
  std::vector<double> up(rows * cols, 0.0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (c * 5.0 >= 50 && c * 5.0 <= 55) up[r * cols + c] = 20.0;
  const TerrainGrid grid({-50, 0}, 5.0, rows, cols, up);
  // From 40 m up at east = 0, aiming at the ground at east = 80 (slope 0.5) hits the ridge first.
  const GroundHit hit = intersect_terrain(ray_from({0, 0, -40}, {0, 2, 1}), grid);
  ASSERT_TRUE(hit);
  EXPECT_LT(hit.point_ned_m.y(), 55.0);
  EXPECT_GT(hit.point_ned_m.y(), 40.0);
}

TEST(Terrain, MissesAreReported) {
  const TerrainGrid grid = sloped_grid();
  EXPECT_EQ(intersect_terrain(ray_from({0, 0, -60}, {0, 1, -0.2}), grid).status, GroundStatus::away);
  EXPECT_EQ(intersect_terrain(ray_from({0, 0, -60}, {1, 0, 0.05}), grid).status, GroundStatus::outside_terrain);
  EXPECT_EQ(intersect_terrain(ray_from({500, 0, -60}, {0, 0, 1}), grid).status, GroundStatus::outside_terrain);
  EXPECT_EQ(intersect_terrain(ray_from({0, 0, 10}, {0, 0, 1}), grid).status, GroundStatus::invalid_input);
}

// A flat grid of 1 m posts with one mast a post wide: no leg over the grid steps over it.
TEST(Terrain, ALegClearsEveryPostItCrossesNotJustSamples) {
  const int rows = 101, cols = 101;
  std::vector<double> up(rows * cols, 0.0);
  up[50 * cols + 57] = 100.0;  // the mast at north 50, east 57 (south-west post at 0, 0)
  const TerrainGrid grid({0, 0}, 1.0, rows, cols, up, TerrainGrid::Holes::allowed);
  // Along east 57.5 (between post columns), north 40 to 70, 40 m up: passes 60 m below the mast's top.
  const Clearance through = clearance_over_posts(grid, {40, 57.5, -40}, {70, 57.5, -40});
  EXPECT_NEAR(through.clearance_m, -60.0, 1e-9);
  EXPECT_NEAR(through.post_ne_m.x(), 50.0, 1e-9);
  EXPECT_NEAR(through.post_ne_m.y(), 57.0, 1e-9);
  // Diagonal legs in every direction across the mast's cell, and a climbing leg: the lowest height over it.
  for (const auto& [a, b] :
       std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{{{0, 7.3, -40}, {100, 107.3, -40}},
                                                                {{100, 107.3, -40}, {0, 7.3, -40}},
                                                                {{80.2, 27.1, -40}, {20.2, 87.1, -40}}})
    EXPECT_NEAR(clearance_over_posts(grid, a, b).clearance_m, -60.0, 1e-9) << a.transpose();
  EXPECT_NEAR(clearance_over_posts(grid, {50.5, 0.5, -10}, {50.5, 100.5, -110}).clearance_m,
              10.0 + 55.5 - 100.0, 1e-9);
  // Legs that start on a grid line next to the mast and head away from it never meet it, and their
  // reverses agree: the starting cell is the one the leg heads into.
  for (const auto& [a, b] : std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{
           {{49, 57.5, -40}, {40, 57.5, -40}}, {{50.5, 56, -40}, {50.5, 40, -40}}}) {
    EXPECT_NEAR(clearance_over_posts(grid, a, b).clearance_m, 40.0, 1e-9) << a.transpose();
    EXPECT_NEAR(clearance_over_posts(grid, b, a).clearance_m, 40.0, 1e-9) << b.transpose();
  }
  EXPECT_TRUE(std::isnan(clearance_over_posts(grid, {std::nan(""), 0, -40}, {1, 1, -40}).clearance_m));
  // A leg a column away, one off the grid, one straight up over a post, one over holes only.
  EXPECT_NEAR(clearance_over_posts(grid, {40, 59.5, -40}, {70, 59.5, -40}).clearance_m, 40.0, 1e-9);
  EXPECT_TRUE(std::isinf(clearance_over_posts(grid, {-5, -5, -40}, {-5, 300, -40}).clearance_m));
  EXPECT_NEAR(clearance_over_posts(grid, {50, 57, -10}, {50, 57, -120}).clearance_m, -90.0, 1e-9);
  std::vector<double> holes(4, std::nan(""));
  holes[0] = 0.0;
  const TerrainGrid holed({0, 0}, 1.0, 2, 2, holes, TerrainGrid::Holes::allowed);
  EXPECT_NEAR(clearance_over_posts(holed, {0.5, 0.5, -3}, {0.6, 0.6, -3}).clearance_m, 3.0, 1e-9);
  // A leg crossing a 2000 x 2000 grid answers in one walk (4000 cells, not 2000^2 posts).
  const TerrainGrid big({0, 0}, 0.01, 2000, 2000, std::vector<double>(2000 * 2000, 1.0));
  EXPECT_NEAR(clearance_over_posts(big, {-1, -1, -5}, {30, 25, -5}).clearance_m, 4.0, 1e-9);
}

// A mast beside the line is no safer than one under it: with a margin, every post within it counts,
// below the leg's lowest height within the margin of the post. Checked against every post of the
// grid, for legs in every direction, level and climbing.
TEST(Terrain, PostsWithinTheMarginOfALegCountToo) {
  const int rows = 61, cols = 81;
  std::vector<double> up(rows * cols, 0.0);
  std::mt19937 rng(7);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  for (int k = 0; k < 40; ++k)
    up[std::uniform_int_distribution<int>(0, rows * cols - 1)(rng)] = uniform(5.0, 60.0);
  const TerrainGrid grid({-3, 2}, 0.5, rows, cols, up, TerrainGrid::Holes::allowed);
  // The mast at post (20, 30) (north 7, east 17), 1.4 m beside a leg along north 5.6.
  up.assign(rows * cols, 0.0);
  up[20 * cols + 30] = 50.0;
  const TerrainGrid mast({-3, 2}, 0.5, rows, cols, up, TerrainGrid::Holes::allowed);
  EXPECT_NEAR(clearance_over_posts(mast, {5.6, 4, -40}, {5.6, 40, -40}).clearance_m, 40.0, 1e-9);
  const Clearance beside = clearance_over_posts(mast, {5.6, 4, -40}, {5.6, 40, -40}, 2.0);
  EXPECT_NEAR(beside.clearance_m, -10.0, 1e-9);
  EXPECT_NEAR(beside.post_ne_m.x(), 7.0, 1e-9);
  EXPECT_NEAR(beside.post_ne_m.y(), 17.0, 1e-9);
  EXPECT_NEAR(clearance_over_posts(mast, {5.6, 4, -40}, {5.6, 40, -40}, 1.3).clearance_m, 40.0, 1e-9);
  // Along north (the strip's along-the-leg bound does not depend on east), 1.4 m east of the mast.
  EXPECT_NEAR(clearance_over_posts(mast, {0, 18.4, -40}, {20, 18.4, -40}, 2.0).clearance_m, -10.0, 1e-9);
  EXPECT_NEAR(clearance_over_posts(mast, {0, 18.4, -40}, {20, 18.4, -40}, 1.3).clearance_m, 40.0, 1e-9);
  // A margin far wider than the grid, a leg far off it: clipped, not overflowed.
  EXPECT_NEAR(clearance_over_posts(mast, {5.6, 4, -40}, {5.6, 40, -40}, 1e12).clearance_m, -10.0, 1e-9);
  EXPECT_TRUE(std::isinf(clearance_over_posts(mast, {1e15, 4, -40}, {1e15, 40, -40}, 2.0).clearance_m));
  // Beyond the leg's end, within the margin of it, and a leg of no length.
  EXPECT_NEAR(clearance_over_posts(mast, {7, 0, -40}, {7, 15.5, -40}, 2.0).clearance_m, -10.0, 1e-9);
  EXPECT_NEAR(clearance_over_posts(mast, {7, 0, -40}, {7, 14.9, -40}, 2.0).clearance_m, 40.0, 1e-9);
  EXPECT_NEAR(clearance_over_posts(mast, {8, 18, -40}, {8, 18, -40}, 2.0).clearance_m, -10.0, 1e-9);

  auto brute = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double margin_m) {
    double best = std::numeric_limits<double>::infinity();
    const Eigen::Vector2d d = (b - a).head<2>();
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) {
        const Eigen::Vector2d p = grid.south_west_corner_m() + 0.5 * Eigen::Vector2d(i, j);
        const double len2 = d.squaredNorm();
        const double t = len2 > 0 ? std::clamp((p - a.head<2>()).dot(d) / len2, 0.0, 1.0) : 0.0;
        if ((a.head<2>() + t * d - p).norm() > margin_m) continue;
        const double reach = len2 > 0 ? margin_m / std::sqrt(len2) : 0.0;
        const double tt = (p - a.head<2>()).dot(d) / std::max(len2, 1e-300);
        auto up_at = [&](double s) { return -(a.z() + std::clamp(s, 0.0, 1.0) * (b.z() - a.z())); };
        best = std::min(best, std::min(up_at(tt - reach), up_at(tt + reach)) - grid.post_up_m(i, j));
      }
    return best;
  };
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d a(uniform(-6.0, 30.0), uniform(-1.0, 45.0), uniform(-80.0, -20.0));
    const Eigen::Vector3d b(uniform(-6.0, 30.0), uniform(-1.0, 45.0), uniform(-80.0, -20.0));
    const double margin_m = uniform(0.1, 4.0);
    const double walked = clearance_over_posts(grid, a, b, margin_m).clearance_m;
    // The margin's posts, or the cells the leg crosses (a post up to a cell's diagonal away).
    EXPECT_LE(walked, brute(a, b, margin_m) + 1e-9)
        << a.transpose() << " -> " << b.transpose() << " " << margin_m;
    EXPECT_GE(walked, brute(a, b, margin_m + 0.5 * std::sqrt(2.0)) - 1e-9)
        << a.transpose() << " -> " << b.transpose();
  }
  EXPECT_TRUE(std::isnan(clearance_over_posts(grid, {0, 3, -40}, {1, 4, -40}, std::nan("")).clearance_m));
  EXPECT_TRUE(std::isnan(clearance_over_posts(grid, {0, 3, -40}, {1, 4, -40}, -1.0).clearance_m));
  // A 2 m corridor over a 0.01 m grid crosses 30 m: its posts, not the grid's.
  const TerrainGrid big({0, 0}, 0.01, 2000, 2000, std::vector<double>(2000 * 2000, 1.0));
  EXPECT_NEAR(clearance_over_posts(big, {-1, -1, -5}, {30, 25, -5}, 2.0).clearance_m, 4.0, 1e-9);
}

TEST(Terrain, BadGridIsRejected) {
  EXPECT_THROW(TerrainGrid({0, 0}, 1.0, 2, 2, {0, 0, 0}), InputError);
  EXPECT_THROW(TerrainGrid({0, 0}, 0.0, 2, 2, {0, 0, 0, 0}), InputError);
  EXPECT_THROW(TerrainGrid({0, 0}, 1.0, 2, 2, {0, 0, std::nan(""), 0}), InputError);
}

}  // namespace
}  // namespace sar::geo
