// The per-frame pipeline of the paper (steps 1-4), with per-stage timings.
#include <sar/detection/detector.hpp>
#include <sar/geo/error.hpp>

#include <chrono>

namespace sar::detection {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

FrameResult fail(FrameStatus status, std::string reason) {
  FrameResult r;
  r.status = status;
  r.reason = std::move(reason);
  return r;
}

}  // namespace

const char* to_string(FrameStatus status) {
  switch (status) {
    case FrameStatus::ok: return "ok";
    case FrameStatus::empty_frame: return "empty_frame";
    case FrameStatus::wrong_type: return "wrong_type";
    case FrameStatus::size_mismatch: return "size_mismatch";
    case FrameStatus::invalid_pose: return "invalid_pose";
  }
  return "?";
}

geo::CameraPose FramePair::camera_pose(const geo::CameraMounting& mount) const {
  return gimbal_world ? geo::camera_pose_from_gimbal(vehicle, *gimbal_world, mount) : geo::camera_pose(vehicle, ptu, mount);
}

Detector::Detector(CameraRig rig, const geo::LocalFrame& frame, geo::Plane ground, DetectorConfig config,
                   const std::filesystem::path& cascade_dir)
    : rig_(std::move(rig)),
      frame_(frame),
      ground_(ground),
      config_(config),
      thermal_(config.thermal, config.encoding),
      classifier_(cascade_dir, config.classifier) {
  if (!(config_.body_length_m > 0.1 && config_.body_length_m < 5.0))
    throw InputError("detection.body_length_m: must be within (0.1, 5) m");
}

FrameResult Detector::process(const FramePair& pair) {
  const auto t0 = Clock::now();
  if (pair.thermal.empty()) return fail(FrameStatus::empty_frame, "thermal frame is empty");
  const bool colour = !pair.colour.empty();
  const int want = config_.encoding == ThermalEncoding::gray8 ? CV_8UC1 : CV_16UC1;
  if (pair.thermal.type() != want)
    return fail(FrameStatus::wrong_type, std::string("thermal frame must be ") +
                                             (want == CV_8UC1 ? "8-bit single-channel" : "16-bit single-channel"));
  if (colour && pair.colour.type() != CV_8UC3 && pair.colour.type() != CV_8UC1)
    return fail(FrameStatus::wrong_type, "colour frame must be 8-bit BGR or grey");
  auto size_ok = [](const cv::Mat& m, const geo::Camera& c) { return m.cols == c.width_px() && m.rows == c.height_px(); };
  if (!size_ok(pair.thermal, rig_.thermal))
    return fail(FrameStatus::size_mismatch, "thermal frame is " + std::to_string(pair.thermal.cols) + "x" +
                                                std::to_string(pair.thermal.rows) + ", calibration says " +
                                                std::to_string(rig_.thermal.width_px()) + "x" +
                                                std::to_string(rig_.thermal.height_px()));
  if (colour && !size_ok(pair.colour, rig_.colour))
    return fail(FrameStatus::size_mismatch, "colour frame is " + std::to_string(pair.colour.cols) + "x" +
                                                std::to_string(pair.colour.rows) + ", calibration says " +
                                                std::to_string(rig_.colour.width_px()) + "x" +
                                                std::to_string(rig_.colour.height_px()));
  try {
    if (!pair.vehicle.position_ned_m.allFinite()) throw InputError("state.position: not finite");
    geo::validate_attitude(pair.vehicle.attitude, "state.attitude");
    geo::validate_ptu(pair.ptu, "state.ptu");
    if (pair.gimbal_world) geo::validate_gimbal(*pair.gimbal_world, "state.gimbal");
  } catch (const InputError& e) {
    return fail(FrameStatus::invalid_pose, e.what());
  }

  FrameResult result;
  View thermal_view{&rig_.thermal, pair.camera_pose(rig_.thermal_mount), ground_, terrain_};
  View colour_view{&rig_.colour, pair.camera_pose(rig_.colour_mount), ground_, terrain_};

  auto t = Clock::now();
  ThermalResult found = thermal_.detect(pair.thermal, thermal_view);
  result.timings.thermal_ms = ms_since(t);
  result.regions_rejected = static_cast<int>(found.regions.size()) - found.kept;

  for (int i = 0; i < found.kept; ++i) {
    t = Clock::now();
    Candidate c;
    c.region = found.regions[i];
    const geo::GroundHit hit = thermal_view.locate(c.region.centre_px);
    if (!hit) continue;  // metric filtering already needed the ground; a miss here is a sky pixel
    c.position_ned_m = hit.point_ned_m;
    c.range_m = hit.range_m;
    c.position = frame_.to_geodetic(hit.point_ned_m);
    if (colour) c.colour_px = geo::project_to_pixel(rig_.colour, colour_view.pose, hit.point_ned_m);
    // The body's axis in the colour image: project the ground ends of the thermal major axis.
    double axis_rad = c.region.orientation_rad, length_px = 0;
    if (c.colour_px) {
      const Eigen::Vector2d dir(std::cos(c.region.orientation_rad), std::sin(c.region.orientation_rad));
      const geo::GroundHit a = thermal_view.locate(c.region.centre_px - 0.5 * c.region.major_px * dir);
      const geo::GroundHit b = thermal_view.locate(c.region.centre_px + 0.5 * c.region.major_px * dir);
      if (a && b) {
        const Eigen::Vector3d along = (b.point_ned_m - a.point_ned_m).normalized();
        const auto pa = geo::project_to_pixel(rig_.colour, colour_view.pose,
                                              hit.point_ned_m - 0.5 * config_.body_length_m * along);
        const auto pb = geo::project_to_pixel(rig_.colour, colour_view.pose,
                                              hit.point_ned_m + 0.5 * config_.body_length_m * along);
        if (pa && pb) {
          axis_rad = std::atan2(pb->y() - pa->y(), pb->x() - pa->x());
          length_px = (*pb - *pa).norm();
        }
      }
    }
    result.timings.geolocation_ms += ms_since(t);
    t = Clock::now();
    if (c.colour_px && length_px > 0 && rig_.colour.in_image(*c.colour_px))
      c.classification = classifier_.classify(pair.colour, *c.colour_px, length_px, axis_rad);
    c.classification_ms = ms_since(t);
    result.timings.classification_ms += c.classification_ms;
    // Without a colour look, only a region standing well out of its frame is evidence (warm canopy
    // and roofs are full of faint ones and of body-sized cores of bigger warm regions).
    if (!c.classification.ran &&
        (c.region.core_of_bigger || c.region.peak_contrast < found.thermal_only_threshold))
      continue;
    result.candidates.push_back(c);
  }
  result.timings.total_ms = ms_since(t0);
  return result;
}

}  // namespace sar::detection
