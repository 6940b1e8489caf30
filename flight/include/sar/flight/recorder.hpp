// Writes a flight in the project's format as it is flown: flight.json first (so a recording cut
// short still reads), then one PNG per image (lossless, so a replay sees the very pixels) and
// one frames.csv row per frame pair with every number at full precision.
#pragma once

#include <sar/flight/flight.hpp>

#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

namespace sar::flight {

/// What a recording says about itself (flight.json).
struct RecordingHeader {
  std::string vehicle_id;
  std::filesystem::path thermal_calibration, colour_calibration;  ///< copied into the recording
  Eigen::Vector3d colour_offset_m = Eigen::Vector3d::Zero();
  ThermalEncoding thermal_encoding = ThermalEncoding::gray8;       ///< gray8 or gray16
  Pointing pointing = Pointing::ptu;
  geo::Geodetic origin;        ///< the map's local frame (ellipsoid heights)
  double ground_alt_m = 0;     ///< the flat ground the detector assumed, above the ellipsoid
  nlohmann::json mission = nlohmann::json::object();  ///< mission keys a replay needs (name, regions, detection)
  nlohmann::json truth;        ///< GeoJSON of the true bodies, or null
};

class FlightWriter {
 public:
  /// Creates `dir` (new or empty) with flight.json and the calibrations. sar::InputError names it.
  FlightWriter(const std::filesystem::path& dir, const RecordingHeader& header);

  /// Appends one frame pair (`colour` may be empty: a thermal-only frame); the state is written
  /// as given, NaN included, so that a replay meets what the live run met.
  void add(double t_s, const cv::Mat& thermal, const cv::Mat& colour, const geo::Geodetic& position,
           const geo::Attitude& vehicle, const geo::PtuAngles& ptu, const geo::GimbalAttitude& gimbal);

  /// Frames written so far.
  [[nodiscard]] long frames() const { return frames_; }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  Pointing pointing_;
  std::ofstream csv_;
  long frames_ = 0;
};

}  // namespace sar::flight
