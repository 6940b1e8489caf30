// Files the operators' tools read: QGroundControl .plan missions (one per vehicle), and the routes
// as GeoJSON LineStrings and KML. Also vehicles.json, the planners' vehicle list.
#pragma once

#include <sar/geo/parameters.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sar/planning/delivery.hpp"
#include "sar/planning/scan.hpp"

namespace sar::planning {

/// MAVLink commands the plans use (MAV_CMD values).
namespace mav_cmd {
inline constexpr int kWaypoint = 16;
inline constexpr int kLand = 21;
inline constexpr int kTakeoff = 22;
inline constexpr int kChangeSpeed = 178;
inline constexpr int kGripper = 211;
inline constexpr int kGimbalPitchYaw = 1000;
inline constexpr int kVideoStart = 2500;
inline constexpr int kVideoStop = 2501;
inline constexpr int kWinch = 42600;
}  // namespace mav_cmd

/// Reads vehicles.json (docs/planning.md): {"vehicles": [{"id": ..., "home": {"lat", "lon",
/// "alt_m"}, ...}]}. Unknown keys, wrong types and out-of-range values throw sar::InputError
/// naming the file and the key path (vehicles[1].max_speed_mps).
/// The numeric keys of a vehicle (vehicles.json, a mission's vehicles): unit, range, meaning.
[[nodiscard]] const std::vector<geo::Parameter<VehicleSpec>>& vehicle_parameters();

[[nodiscard]] std::vector<VehicleSpec> parse_vehicles(const nlohmann::json& doc, const std::string& source);
[[nodiscard]] std::vector<VehicleSpec> read_vehicles(const std::filesystem::path& file);

/// QGroundControl plan (fileType "Plan") of one vehicle's scan: take-off at home, transit, gimbal
/// down and video on at S, the sweeps, video off at E, transit, land at home; the no-fly zones
/// as exclusion polygons in the geoFence.
[[nodiscard]] nlohmann::json scan_plan_file(const ScanPlan& plan, std::size_t vehicle,
                                            const ScanProblem& problem);
/// The same for one vehicle's deliveries: per trip take-off at the base, legs, at each body a hold
/// and the drop (winch or gripper), back to the base and land.
[[nodiscard]] nlohmann::json delivery_plan_file(const DeliveryPlan& plan, std::size_t vehicle,
                                                const DeliveryProblem& problem);

/// Routes as a FeatureCollection of LineStrings (properties: vehicle, kind) plus, for deliveries,
/// Points for the bodies (served or unreachable, with the reason).
[[nodiscard]] nlohmann::json scan_routes_geojson(const ScanPlan& plan, const ScanProblem& problem);
[[nodiscard]] nlohmann::json delivery_routes_geojson(const DeliveryPlan& plan,
                                                     const DeliveryProblem& problem);
[[nodiscard]] std::string routes_kml(const nlohmann::json& routes_geojson, const std::string& name);

/// Metrics as JSON (what `sar plan ... --json` prints).
[[nodiscard]] nlohmann::json to_json(const ScanPlan& plan);
[[nodiscard]] nlohmann::json to_json(const DeliveryPlan& plan, const DeliveryProblem& problem);

/// Writes scan-<id>.plan per vehicle, scan-routes.geojson and scan-routes.kml into `dir`.
void write_scan_files(const std::filesystem::path& dir, const ScanPlan& plan, const ScanProblem& problem);
/// Writes delivery-<id>.plan per vehicle, delivery-routes.geojson and delivery-routes.kml.
void write_delivery_files(const std::filesystem::path& dir, const DeliveryPlan& plan,
                          const DeliveryProblem& problem);

}  // namespace sar::planning
