// The simulated world, as read from a world file (docs/world-format.md): where things are and
// what they look like to the cameras. Truth lives here; the platform reports measured state.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sar/geo/geodesy.hpp"
#include "sar/geo/ground.hpp"
#include "sar/geo/polygon.hpp"

namespace sar::sim {

/// What covers the ground: sets the colour texture and the apparent temperature.
enum class CoverClass { Grass, Asphalt, Gravel, Trees, Water, Roof, Sand };
[[nodiscard]] std::string to_string(CoverClass c);

/// Appearance of a cover class (docs/world-format.md lists the table).
struct CoverAppearance {
  double temperature_c;     ///< apparent temperature, degrees C
  double temperature_sd_c;  ///< texture spread of the temperature
  std::array<int, 3> bgr;   ///< mean colour
  int colour_sd;            ///< texture spread of the colour (0..255)
};
[[nodiscard]] const CoverAppearance& appearance(CoverClass c);

struct GroundCover {
  CoverClass cover = CoverClass::Grass;
  geo::Polygon polygon;  ///< local frame (x = east_m, y = north_m)
};

enum class BodyKind { Person, Dummy };

struct Body {
  std::string id;
  Eigen::Vector2d position_ne_m;  ///< local frame, on the terrain
  double heading_deg = 0.0;       ///< direction of the head, clockwise from north
  BodyKind kind = BodyKind::Person;
  double temperature_c = 34.0;  ///< apparent surface temperature
};

enum class DistractorKind { Car, Animal, WarmRoof, Fire, Vent };
[[nodiscard]] std::string to_string(DistractorKind k);

struct Distractor {
  Eigen::Vector2d position_ne_m;
  DistractorKind kind = DistractorKind::Car;
  double length_m = 4.5, width_m = 1.8;
  double heading_deg = 0.0;
  double temperature_c = 40.0;
};

/// Every error source of the measured state (defaults: the paper's uncorrected GPS and its rig).
struct ErrorModel {
  double gps_bias_sd_m = 1.6;     ///< per-flight horizontal bias, each axis
  double gps_bias_tau_s = 600.0;  ///< correlation time of the bias (first-order Gauss-Markov)
  double gps_noise_sd_m = 0.3;    ///< white noise per fix, each axis
  double gps_alt_noise_sd_m = 0.5;
  double attitude_noise_sd_deg = 0.3;  ///< roll, pitch, yaw measurement noise
  double ptu_noise_sd_deg = 0.2;       ///< PTU angle readings
  double vibration_sd_deg = 0.4;       ///< spring-mounted platform oscillation amplitude
  double vibration_hz = 7.0;
  std::array<double, 3> mount_misalignment_deg{0.5, -0.4, 0.3};  ///< roll, pitch, yaw of the camera mount
  double state_time_offset_s = 0.02;  ///< state estimate older than the image by this
  double ptu_time_offset_s = 0.03;    ///< PTU reading older than the image by this

  /// All sources off (the measured state is the truth).
  [[nodiscard]] static ErrorModel none();
};

struct Wind {
  double speed_mps = 3.0;
  double from_deg = 270.0;  ///< where the wind comes from, clockwise from north
  double gust_sd_mps = 1.0;
};

struct World {
  geo::Geodetic origin;
  double ground_height_m = 0.0;             ///< flat terrain: height above the origin
  std::optional<geo::TerrainGrid> terrain;  ///< or a height grid (heights above the origin)
  CoverClass background = CoverClass::Grass;
  std::vector<GroundCover> cover;  ///< later entries lie on top of earlier ones
  std::vector<Body> bodies;
  std::vector<Distractor> distractors;
  ErrorModel errors;
  Wind wind;
  std::uint32_t seed = 1;

  /// Height of the ground above the origin at (north, east).
  [[nodiscard]] double ground_up_m(double north_m, double east_m) const;
  /// How far the straight leg a -> b (NED) passes above the ground: over a height grid, above
  /// the highest post of every cell it crosses and of every post within `margin_m` of it
  /// (geo::clearance_over_posts); over flat ground, at its lower end.
  [[nodiscard]] geo::Clearance clearance_over_ground(const Eigen::Vector3d& a_ned_m,
                                                     const Eigen::Vector3d& b_ned_m,
                                                     double margin_m = 0.0) const;
  /// The cover class at (north, east): the last polygon containing it, else the background.
  [[nodiscard]] CoverClass cover_at(double north_m, double east_m) const;
};

/// Parses a world document. Unknown keys, wrong types, out-of-range or missing values, a body or
/// distractor off the terrain grid throw sar::InputError naming `source` and the key path
/// (`world.json: bodies[3].heading_deg: ...`).
/// A DEM terrain's file is relative to `base_dir`.
[[nodiscard]] World parse_world(const nlohmann::json& doc, const std::string& source,
                                const std::filesystem::path& base_dir = ".");
[[nodiscard]] World read_world(const std::filesystem::path& file);

}  // namespace sar::sim
