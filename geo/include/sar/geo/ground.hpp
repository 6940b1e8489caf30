// Rays against the ground: the plane of the paper's Eq. 3-4, and a terrain height grid by ray
// marching and bisection (the paper's proposed relaxation of the flat-world assumption).
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace sar::geo {

/// A half-line in the local NED frame.
struct Ray {
  Eigen::Vector3d origin_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_ned = Eigen::Vector3d::UnitZ();  ///< unit length
};

/// The plane through point_ned_m with unit normal normal_ned (Eq. 3: (v_T - v_G) . n = 0).
struct Plane {
  Eigen::Vector3d point_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_ned = Eigen::Vector3d::UnitZ();

  /// The level plane `down_m` below the origin (normal along Down).
  [[nodiscard]] static Plane level(double down_m) {
    return Plane{Eigen::Vector3d(0.0, 0.0, down_m), Eigen::Vector3d::UnitZ()};
  }
};

/// Why a ray did or did not meet the ground.
enum class GroundStatus {
  ok,              ///< the ray meets the ground at point_ned_m
  parallel,        ///< the ray runs parallel to the plane
  away,            ///< the ray points away from the ground (e.g. at the sky)
  beyond_range,    ///< it would meet the ground farther than the maximum range
  outside_terrain, ///< the ray leaves the terrain grid before meeting it
  invalid_input,   ///< NaN or a zero direction
};

/// Outcome of a ray-ground intersection: a value, not an exception (it happens every frame).
struct GroundHit {
  GroundStatus status = GroundStatus::invalid_input;
  Eigen::Vector3d point_ned_m = Eigen::Vector3d::Zero();
  double range_m = 0.0;  ///< distance from the ray origin
  std::string reason;    ///< empty when ok
  [[nodiscard]] explicit operator bool() const { return status == GroundStatus::ok; }
};

inline constexpr double kDefaultMaxRange_m = 10'000.0;

/// Eq. 4: v_T = v_C + ((v_G - v_C) . n / (v_cam . n)) v_cam.
[[nodiscard]] GroundHit intersect_plane(const Ray& ray, const Plane& plane,
                                        double max_range_m = kDefaultMaxRange_m);

/// Terrain heights on a regular north-east grid, bilinear between posts. Heights are "up" in
/// metres relative to the local frame's origin (the negative of NED down).
class TerrainGrid {
 public:
  /// Whether posts may be NaN: holes where an elevation model has no data (a ray meeting one
  /// meets no ground).
  enum class Holes { refused, allowed };

  /// @param south_west_ne_m position (north, east) of post (0, 0)
  /// @param spacing_m distance between posts, both axes
  /// @param rows posts along north; @param cols posts along east
  /// @param heights_up_m row-major (row = north index), rows * cols values, finite (or NaN for a
  /// hole when `holes` allows; at least one post must hold a height)
  TerrainGrid(Eigen::Vector2d south_west_ne_m, double spacing_m, int rows, int cols,
              std::vector<double> heights_up_m, Holes holes = Holes::refused);

  /// @return whether (north, east) lies on the grid.
  [[nodiscard]] bool contains(double north_m, double east_m) const;
  /// @return the interpolated height (up, metres) at (north, east); NaN outside the grid or next
  /// to a hole.
  [[nodiscard]] double height_up_m(double north_m, double east_m) const;
  /// (north, east) of post (0, 0) and of the last post.
  [[nodiscard]] Eigen::Vector2d south_west_corner_m() const { return sw_ne_m_; }
  [[nodiscard]] Eigen::Vector2d north_east_corner_m() const;
  [[nodiscard]] int rows() const { return rows_; }
  [[nodiscard]] int cols() const { return cols_; }
  [[nodiscard]] double spacing_m() const { return spacing_m_; }
  /// The height of post (row, col) (NaN for a hole); both in range.
  [[nodiscard]] double post_up_m(int row, int col) const {
    return up_m_[static_cast<std::size_t>(row) * static_cast<std::size_t>(cols_) +
                 static_cast<std::size_t>(col)];
  }
  [[nodiscard]] double max_height_up_m() const { return max_up_m_; }
  [[nodiscard]] double min_height_up_m() const { return min_up_m_; }

 private:
  Eigen::Vector2d sw_ne_m_;
  double spacing_m_;
  int rows_, cols_;
  std::vector<double> up_m_;
  double min_up_m_, max_up_m_;
};

/// The least height of a straight leg above the terrain's posts, and where.
struct Clearance {
  double clearance_m = std::numeric_limits<double>::infinity();  ///< +inf: the leg never crosses the grid
  Eigen::Vector2d post_ne_m = Eigen::Vector2d::Zero();           ///< the post that comes closest
};

/// How far the leg from `a_ned_m` to `b_ned_m` passes above the highest post of every grid cell it
/// crosses (a post, not the surface between posts: a mast one post wide is never stepped over). The
/// leg's lowest height within each cell is taken. With `margin_m`, every post within that
/// horizontal distance of the leg counts too, below the leg's lowest height within `margin_m`
/// along the leg of the post's projection on it (a vehicle flying the leg drifts sideways; a mast
/// beside the line is no safer than one under it). Holes are skipped; a leg that is not finite,
/// or a margin that is NaN, infinite or negative, is NaN (callers refuse NaN). Linear in the cells
/// crossed and the posts within the margin.
[[nodiscard]] Clearance clearance_over_posts(const TerrainGrid& terrain, const Eigen::Vector3d& a_ned_m,
                                             const Eigen::Vector3d& b_ned_m, double margin_m = 0.0);

/// First intersection of a ray with the terrain: from where the ray comes down to the highest post
/// inside the grid, march in steps of half a grid spacing, then bisect the bracketing step to
/// `tolerance_m`. A ray that starts outside the grid may enter it.
[[nodiscard]] GroundHit intersect_terrain(const Ray& ray, const TerrainGrid& terrain,
                                          double max_range_m = kDefaultMaxRange_m,
                                          double tolerance_m = 1e-6);

}  // namespace sar::geo
