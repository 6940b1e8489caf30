// A camera over the ground, for the detector: pixel to ground, sampling distance, footprint.
#include <sar/detection/view.hpp>
#include <sar/db/database.hpp>

namespace sar::detection {

geo::GroundHit View::locate(const Eigen::Vector2d& pixel) const {
  return terrain ? geo::locate_on_terrain(*camera, pose, pixel, *terrain)
                 : geo::locate_on_plane(*camera, pose, pixel, ground);
}

double View::ray_down_component(const Eigen::Vector2d& pixel) const {
  return geo::pixel_ray(*camera, pose, pixel).direction_ned.z();
}

std::optional<double> View::ground_distance_m(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const geo::GroundHit ga = locate(a), gb = locate(b);
  if (!ga || !gb) return std::nullopt;
  return (ga.point_ned_m - gb.point_ned_m).norm();
}

std::optional<double> View::gsd_m_per_px(const Eigen::Vector2d& pixel) const {
  const auto du = ground_distance_m(pixel - Eigen::Vector2d(0.5, 0), pixel + Eigen::Vector2d(0.5, 0));
  const auto dv = ground_distance_m(pixel - Eigen::Vector2d(0, 0.5), pixel + Eigen::Vector2d(0, 0.5));
  if (!du || !dv) return std::nullopt;
  return std::sqrt(*du * *dv);
}

geo::Polygon View::footprint(double inset_px, int samples_per_edge, double max_range_m) const {
  return terrain ? geo::footprint_on_terrain(*camera, pose, *terrain, samples_per_edge, max_range_m, inset_px)
                 : geo::footprint_on_plane(*camera, pose, ground, samples_per_edge, max_range_m, inset_px);
}

geo::Polygon observed_footprint(const View& view, double body_length_m, double margin_m) {
  const auto gsd = view.gsd_m_per_px({0.5 * (view.camera->width_px() - 1), 0.5 * (view.camera->height_px() - 1)});
  const double inset_px = gsd ? db::FrameInset::inset_m(body_length_m, margin_m) / *gsd : 0.0;
  return view.footprint(inset_px);
}

}  // namespace sar::detection
