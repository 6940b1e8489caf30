// Coverage by rasterisation: each vehicle's footprint painted along its timed route, dwell time
// summed per cell. This checks the planner's guarantee independently of how the lines were laid.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "sar/planning/scan.hpp"

namespace bg = boost::geometry;

namespace sar::planning {

void evaluate_coverage(ScanPlan& plan, const ScanProblem& problem, const ScanConfig& config) {
  geo::Box env;
  bg::envelope(plan.free_area, env);
  const double res = config.raster_m;
  const int cols = static_cast<int>(std::ceil((env.max_corner().x() - env.min_corner().x()) / res)) + 1;
  const int rows = static_cast<int>(std::ceil((env.max_corner().y() - env.min_corner().y()) / res)) + 1;
  const double x0 = env.min_corner().x(), y0 = env.min_corner().y();
  // Row r, column c is the cell centred at (x0 + c res, y0 + r res).
  cv::Mat1b inside(rows, cols, uchar{0});
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (bg::covered_by(geo::PointEN{x0 + c * res, y0 + r * res}, plan.free_area)) inside(r, c) = 1;

  cv::Mat1f best(rows, cols, 0.0f);
  cv::Mat1b mask(rows, cols, uchar{0});
  constexpr int kShift = 4;  // sub-cell precision for fillPoly
  for (std::size_t v = 0; v < plan.vehicles.size(); ++v) {
    const VehicleScan& scan = plan.vehicles[v];
    if (scan.route.empty()) continue;
    const VehicleSpec& spec = problem.vehicles[v];
    const Timing timing(scan.route, MotionLimits{spec.max_accel_mps2, spec.max_yaw_rate_dps});
    const double t_on = timing.arrival_s()[scan.scan_start], t_off = timing.arrival_s()[scan.scan_end];
    cv::Mat1f dwell(rows, cols, 0.0f);
    const float dt = static_cast<float>(config.raster_dt_s);
    for (double t = t_on + 0.5 * config.raster_dt_s; t < t_off; t += config.raster_dt_s) {
      const Timing::Sample s = timing.at(t);
      const double sh = std::sin(s.heading_rad), ch = std::cos(s.heading_rad);
      std::vector<cv::Point> poly;
      for (const auto& p : scan.sweep.footprint_track) {  // x = right, y = forward
        const double e = s.position.x() + p.x() * ch + p.y() * sh;
        const double n = s.position.y() - p.x() * sh + p.y() * ch;
        poly.emplace_back(static_cast<int>(std::lround((e - x0) / res * (1 << kShift))),
                          static_cast<int>(std::lround((n - y0) / res * (1 << kShift))));
      }
      cv::Rect box = cv::boundingRect(poly);
      box =
          cv::Rect(box.x >> kShift, box.y >> kShift, (box.width >> kShift) + 2, (box.height >> kShift) + 2) &
          cv::Rect(0, 0, cols, rows);
      if (box.empty()) continue;
      mask(box).setTo(0);
      cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(1), cv::LINE_8, kShift);
      cv::Mat1f roi = dwell(box);
      cv::add(roi, cv::Scalar(dt), roi, mask(box));
    }
    best = cv::max(best, dwell);
  }
  double min_dwell = std::numeric_limits<double>::infinity();
  long covered = 0, total = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if (!inside(r, c)) continue;
      ++total;
      min_dwell = std::min(min_dwell, static_cast<double>(best(r, c)));
      if (best(r, c) >= config.min_observation_s) ++covered;
    }
  plan.metrics.coverage = total ? static_cast<double>(covered) / total : 0.0;
  plan.metrics.min_observation_s = total ? min_dwell : 0.0;
}

}  // namespace sar::planning
