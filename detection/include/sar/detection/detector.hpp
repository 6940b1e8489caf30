// One call per frame pair: thermal candidates -> ground positions -> colour windows -> cascades.
#pragma once

#include <sar/db/database.hpp>
#include <sar/detection/classifier.hpp>
#include <sar/detection/thermal.hpp>
#include <sar/geo/geodesy.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sar::detection {

/// The camera pair on the PTU head (the paper's rig: thermal and colour rigidly together).
struct CameraRig {
  geo::Camera thermal;
  geo::CameraMounting thermal_mount;
  geo::Camera colour;
  geo::CameraMounting colour_mount;
};

struct DetectorConfig {
  ThermalConfig thermal;
  ClassifierConfig classifier;
  ThermalEncoding encoding = ThermalEncoding::gray8;
  double body_length_m = db::FrameInset::kDefaultBodyLength_m;  ///< expected body length, sizes the colour window
};

/// One measured vehicle state and its frame pair.
struct FramePair {
  cv::Mat thermal;  ///< CV_8UC1 (gray8) or CV_16UC1 (radiometric16), the thermal camera's size
  cv::Mat colour;   ///< CV_8UC3 BGR or CV_8UC1, the colour camera's size; empty: thermal-only
  geo::VehiclePose vehicle;
  geo::PtuAngles ptu;  ///< the camera's pointing relative to the body...
  double t_s = 0;      ///< capture time, seconds
  std::optional<geo::GimbalAttitude> gimbal_world;  ///< ...unless a gimbal reports it in the world frame

  /// The pose of a camera on the rig: through the PTU angles, or the world-frame gimbal.
  [[nodiscard]] geo::CameraPose camera_pose(const geo::CameraMounting& mount) const;
};

/// A geolocated, classified candidate.
struct Candidate {
  ThermalRegion region;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  geo::Geodetic position;
  double range_m = 0;
  std::optional<Eigen::Vector2d> colour_px;  ///< Eq. 6; nothing when behind the colour camera
  Classification classification;
  double classification_ms = 0;  ///< wall time of this candidate's classification (its share of the stage)
};

/// Wall time of each stage, milliseconds.
struct StageTimings {
  double thermal_ms = 0, geolocation_ms = 0, classification_ms = 0, total_ms = 0;
};

enum class FrameStatus {
  ok,
  empty_frame,    ///< a frame holds no pixels
  wrong_type,     ///< pixel type not what the encoding needs
  size_mismatch,  ///< a frame's size differs from its camera's calibration
  invalid_pose,   ///< NaN or out-of-range vehicle state or PTU angles
};
[[nodiscard]] const char* to_string(FrameStatus status);

struct FrameResult {
  FrameStatus status = FrameStatus::ok;
  std::string reason;  ///< empty when ok
  std::vector<Candidate> candidates;
  int regions_rejected = 0;
  StageTimings timings;
  [[nodiscard]] explicit operator bool() const { return status == FrameStatus::ok; }
};

/// The per-frame perception of one vehicle. No global state; not shared between threads (each
/// vehicle's plugin instance owns one).
class Detector {
 public:
  Detector(CameraRig rig, const geo::LocalFrame& frame, geo::Plane ground, DetectorConfig config,
           const std::filesystem::path& cascade_dir = BodyClassifier::default_cascade_dir());
  /// Uses the terrain grid instead of the plane (kept by reference: it must outlive the detector).
  void set_terrain(const geo::TerrainGrid* terrain) { terrain_ = terrain; }
  [[nodiscard]] const geo::TerrainGrid* terrain() const { return terrain_; }
  [[nodiscard]] const geo::Plane& ground() const { return ground_; }

  /// Never throws for bad frames: they come back as a status with a reason. A pair without a
  /// colour frame is thermal-only: candidates are found and located, none is classified.
  [[nodiscard]] FrameResult process(const FramePair& pair);

  [[nodiscard]] const CameraRig& rig() const { return rig_; }
  /// A learned person check for the thermal stage (ThermalDetector::set_region_model).
  void set_region_model(std::shared_ptr<const RegionModel> model) { thermal_.set_region_model(std::move(model)); }

 private:
  CameraRig rig_;
  geo::LocalFrame frame_;
  geo::Plane ground_;
  const geo::TerrainGrid* terrain_ = nullptr;
  DetectorConfig config_;
  ThermalDetector thermal_;
  BodyClassifier classifier_;
};

}  // namespace sar::detection
