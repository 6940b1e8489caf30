// A recorded flight: the project's interchange format (docs/flight-format.md), and what every
// reader of real recordings (DJI stills, video with telemetry) turns its files into. Positions are
// WGS84 with heights above the ellipsoid once read (the file's vertical datum applied); angles are
// radians inside, degrees in the files.
#pragma once

#include <sar/geo/camera.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/rotation.hpp>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sar::flight {

class Telemetry;

/// How the camera's pointing is given.
enum class Pointing {
  ptu,           ///< pan/tilt relative to the body (the paper's rig), with the vehicle's attitude
  gimbal_world,  ///< gimbal roll/pitch/yaw in the world frame (DJI and most stabilised gimbals)
};
[[nodiscard]] const char* to_string(Pointing p);

/// How the thermal images encode warmth.
enum class ThermalEncoding {
  gray8,    ///< 8-bit grey, warmer is brighter (automatic gain)
  gray16,   ///< 16-bit radiometric counts
  palette,  ///< a false-colour palette (3 channels): turned into 8-bit warmth before detection
};
[[nodiscard]] const char* to_string(ThermalEncoding e);

/// One camera of the flight: its calibration and where it came from.
struct CameraSource {
  std::optional<geo::Camera> camera;  ///< nothing until known (a video reader sets it from the stream)
  std::filesystem::path calibration;  ///< the calibration YAML, absolute; empty when from EXIF
  std::string intrinsics_from;        ///< "calibration <file>" or "EXIF: ..." (said in every report)
};

/// The thermal stream's encoding and the pixels that are not the scene.
struct ThermalSettings {
  ThermalEncoding encoding = ThermalEncoding::gray8;
  std::string palette = "auto";       ///< palette encoding: "auto" (recovered from the frames) or a name
  std::string mask;                   ///< "" (none), "auto" (found from the frames) or a mask image, absolute
  std::vector<std::array<int, 4>> mask_rectangles;  ///< [x, y, width, height] px, not the scene
};

/// One frame pair as recorded: its files (or its video frame) and the measured state.
struct FrameRecord {
  double t_s = std::numeric_limits<double>::quiet_NaN();  ///< capture time on the flight's clock; NaN: unread
  std::filesystem::path thermal_file;      ///< absolute; empty for a video frame
  std::filesystem::path colour_file;       ///< absolute; empty: no colour frame (thermal-only)
  geo::Geodetic position;                  ///< WGS84, height above the ellipsoid
  geo::Attitude vehicle;                   ///< roll, pitch, yaw (NED)
  geo::PtuAngles ptu;                      ///< Pointing::ptu
  geo::GimbalAttitude gimbal;              ///< Pointing::gimbal_world
  std::string source;                      ///< where it came from, for messages ("frames.csv row 12")
  std::string problem;                     ///< non-empty: unusable, and why (file, row, column)
};

/// Marks the usable frames (no problem yet) whose times do not rise with the flight's: those
/// outside the longest run of them whose times rise strictly, the earliest run when several are as
/// long (one time far out of line drops itself, not every frame after it). Each is "time
/// backwards" (not after the frame kept before it) or "time out of order" (after frames that follow
/// it), naming its source and `what` (the column or tag its time came from).
void mark_times_out_of_order(std::vector<FrameRecord>& frames, const std::string& what);

/// Marks the usable frames (no problem yet, in time order) that lie off the flight's track: those
/// outside the longest chain of frames each within reach of the one before it (kPositionNoise_m
/// plus kFastest_mps for the time between them), so that a GPS glitch or a position typed wrong
/// drops itself rather than placing its candidates (and its footprint) kilometres off. Each is
/// "position jump", naming its source, how far off it lay and in how long.
void mark_position_jumps(std::vector<FrameRecord>& frames);
inline constexpr double kFastest_mps = 75.0;      ///< beyond any helicopter or drone of this class
inline constexpr double kPositionNoise_m = 30.0;  ///< a receiver's noise and multipath between two fixes

/// A flight as read: what flight.json says (or what a reader found), and its frames.
struct Flight {
  std::filesystem::path path;     ///< the folder or the video file, absolute
  std::string kind;               ///< "sar-flight", "dji-stills" or "video"
  std::string vehicle_id = "uav1";
  Pointing pointing = Pointing::ptu;
  geo::VerticalDatum datum;       ///< of the file's altitudes (positions here are already ellipsoidal)
  std::optional<double> ground_alt_m;        ///< the take-off ground, above the ellipsoid
  std::optional<geo::Geodetic> origin;       ///< the map's local frame, when the file gives one
  CameraSource thermal_camera;
  ThermalSettings thermal;
  std::optional<CameraSource> colour_camera;  ///< nothing: a thermal-only flight
  Eigen::Vector3d colour_offset_m = Eigen::Vector3d::Zero();  ///< colour camera on the PTU head
  std::string start_utc;                      ///< ISO 8601 time of t_s = 0, when known
  std::optional<std::filesystem::path> truth; ///< GeoJSON of the true bodies (simulated recordings)
  nlohmann::json mission = nlohmann::json::object();  ///< the mission keys the recording kept
  std::vector<FrameRecord> frames;            ///< in file order (video: filled while reading)
  std::vector<std::string> notes;             ///< what a reader had to assume, for the report
  // Video + telemetry (kind "video").
  std::filesystem::path thermal_video, colour_video;
  std::shared_ptr<const Telemetry> telemetry;
  double time_offset_s = 0;        ///< added to telemetry times to put them on the video's clock
  double max_telemetry_gap_s = 1;  ///< frames between samples farther apart than this are dropped
};

/// What a caller may add to or override in a flight as read.
struct ReadOptions {
  std::filesystem::path telemetry;      ///< video: the telemetry CSV (default: beside the video)
  std::optional<double> time_offset_s;  ///< video: telemetry clock -> video clock
  std::optional<double> max_telemetry_gap_s;
  std::filesystem::path thermal_camera, colour_camera;  ///< calibration YAMLs to use instead
  std::string vehicle_id;               ///< overrides the file's
  std::optional<ThermalEncoding> thermal_encoding;  ///< overrides what the files say or look like
  std::string palette;                  ///< overrides the thermal palette ("auto" or a name)
  std::string mask;                     ///< overrides the mask: "none", "auto" or a mask image
  std::optional<geo::VerticalDatum> datum;  ///< of the altitudes, where the files do not say
  std::optional<double> ground_alt_m;   ///< the take-off ground (in that datum), where the files do not say
};

/// Reads a flight by its content: a folder with flight.json (the project's format), a folder of
/// DJI stills (no flight.json), or a video file with its telemetry. sar::InputError names the
/// file, the row and the column for what makes the flight unreadable; a frame that alone is bad
/// (a NaN, time going backwards, a missing image) is kept with its `problem`.
[[nodiscard]] Flight read_flight(const std::filesystem::path& path, const ReadOptions& options = {});

/// The project's format only: `dir/flight.json` and `dir/frames.csv`.
[[nodiscard]] Flight read_flight_folder(const std::filesystem::path& dir, const ReadOptions& options = {});

/// Whether a folder holds several flights (sub-folders with flight.json, as `--record` writes):
/// their folders, sorted; empty when `dir` is itself a flight or holds none.
[[nodiscard]] std::vector<std::filesystem::path> flights_in(const std::filesystem::path& dir);

using sar::check_vehicle_id;  // geo/error.hpp: the one rule for a vehicle id

/// The columns of frames.csv, in the order the writer puts them.
[[nodiscard]] const std::vector<std::string>& frame_columns(Pointing pointing);

}  // namespace sar::flight
