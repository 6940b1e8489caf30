// A mission file (docs/mission-format.md), validated whole before anything moves: every error names
// the file and the key path, and is a sar::InputError (exit code 2).
#pragma once

#include <sar/db/database.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/polygon.hpp>
#include <sar/geo/rotation.hpp>
#include <sar/planning/scan.hpp>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace sar::executive {

struct MissionVehicle {
  planning::VehicleSpec spec;
  std::filesystem::path thermal_camera, colour_camera;  ///< absolute
  Eigen::Vector3d colour_offset_m = Eigen::Vector3d::Zero();  ///< in the PTU head frame
  geo::PtuAngles ptu{0.0, -M_PI / 2};
  double frame_rate_hz = 25.0;
};

/// A real elevation model under the detector (mission key `terrain`).
struct TerrainChoice {
  std::filesystem::path file;  ///< absolute
  geo::VerticalDatum datum;
  std::optional<double> spacing_m;  ///< posts of the local grid; default the file's resolution
};

struct PluginChoice {
  std::string name;       ///< file <name>.so in a plugin directory
  nlohmann::json config;  ///< handed to the plugin (the host adds base_dir for a platform)
};

struct Mission {
  std::filesystem::path file;
  std::string name;
  geo::Geodetic origin;
  geo::MultiPolygon area;            ///< local metres
  nlohmann::json area_geojson;       ///< the search area as given
  nlohmann::json excluded_geojson;   ///< every excluded region, one FeatureCollection
  geo::MultiPolygon no_fly;          ///< excluded regions of kind no_fly (the planner avoids them)
  std::vector<MissionVehicle> vehicles;
  std::optional<TerrainChoice> terrain;  ///< none: flat ground at each vehicle's home
  std::filesystem::path basemap;         ///< an orthophoto GeoTIFF under map.png; empty: none
  planning::ScanConfig scan;
  nlohmann::json detection = nlohmann::json::object();  ///< body_detector keys (validated by it)
  nlohmann::json saliency = nlohmann::json::object();
  db::SaliencyRule saliency_rule;  ///< of `saliency`; also merges the vehicles' maps and sets the scan's guarantee
  PluginChoice platform, detector;
  std::vector<std::filesystem::path> plugin_dirs;  ///< absolute; empty: the default directory
  struct Delivery {
    geo::Geodetic base;
    std::vector<planning::VehicleSpec> vehicles;
  };
  std::optional<Delivery> delivery;
};

/// The onboard map file of a vehicle in a run's output folder.
[[nodiscard]] std::string onboard_map_name(const std::string& vehicle_id);

/// A number of the detector's configuration: the mission's `detection` key, the detector's own
/// `config` on top, else `fallback` (what the body detector will be given).
[[nodiscard]] double detection_number(const Mission& mission, const std::string& key, double fallback);

/// Parses a mission document; relative file names are relative to `base_dir`.
[[nodiscard]] Mission parse_mission(const nlohmann::json& doc, const std::string& source,
                                    const std::filesystem::path& base_dir);
[[nodiscard]] Mission read_mission(const std::filesystem::path& file);

}  // namespace sar::executive
