// A camera at a pose above a ground model: what detection needs from geo/ for one frame.
#pragma once

#include <sar/geo/projection.hpp>

#include <optional>

namespace sar::detection {

/// Camera, pose and ground (a plane, or a terrain grid when one is given).
struct View {
  const geo::Camera* camera = nullptr;
  geo::CameraPose pose;
  geo::Plane ground = geo::Plane::level(0.0);
  const geo::TerrainGrid* terrain = nullptr;  ///< when set, used instead of the plane

  /// Pixel -> ground point.
  [[nodiscard]] geo::GroundHit locate(const Eigen::Vector2d& pixel) const;
  /// Down component of the pixel's unit viewing ray: sin of its depression below the horizon.
  [[nodiscard]] double ray_down_component(const Eigen::Vector2d& pixel) const;
  /// Ground sampling distance (m/px) at a pixel; nothing when it misses the ground.
  [[nodiscard]] std::optional<double> gsd_m_per_px(const Eigen::Vector2d& pixel) const;
  /// Ground distance (m) between the ground points of two pixels; nothing when either misses.
  [[nodiscard]] std::optional<double> ground_distance_m(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
  /// The image border (inset by `inset_px`) on the ground; rays that miss are cut at
  /// `max_range_m` horizontally (geo::footprint_on_plane / footprint_on_terrain).
  [[nodiscard]] geo::Polygon footprint(double inset_px, int samples_per_edge = 8, double max_range_m = 1'000.0) const;
};

/// Where a location in view earns T_frame: the part of the frame where a body could be seen whole
/// and classified, the thermal frame inset by the colour window's half-height (0.7 body lengths,
/// at the ground sampling distance of the image centre) and by the expected position error
/// (`margin_m`: the footprint comes from the measured pose, the pixels from the true one). Counting
/// the frame's rim too would let a body sliding out of view lose p_body it could never earn.
/// A centre that misses the ground insets nothing.
[[nodiscard]] geo::Polygon observed_footprint(const View& thermal_view, double body_length_m, double margin_m);

}  // namespace sar::detection
