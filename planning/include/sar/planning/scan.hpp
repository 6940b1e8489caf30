// The scan-pattern planner: the operator's search area -> one route per helicopter whose camera
// sees every point of the area (outside no-fly zones) for at least the saliency map's minimum
// observation time.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sar/db/database.hpp"
#include "sar/geo/camera.hpp"
#include "sar/geo/geodesy.hpp"
#include "sar/geo/polygon.hpp"
#include "sar/geo/rotation.hpp"
#include "sar/planning/path_planner.hpp"
#include "sar/planning/route.hpp"

namespace sar::planning {

/// One helicopter as the planners see it (vehicles.json, docs/planning.md).
struct VehicleSpec {
  std::string id;
  geo::Geodetic home;           ///< take-off and landing point (the ground height for the scan)
  double altitude_m = 50.0;     ///< scan and transit height above home
  double max_speed_mps = 10.0;  ///< cruise (transit) speed; the scan speed is at most this
  double max_accel_mps2 = 1.5;
  double max_yaw_rate_dps = 30.0;
  double climb_rate_mps = 2.0;  ///< take-off and landing
  // Delivery
  int packages_per_trip = 1;
  double endurance_s = 1200.0;    ///< longest trip, take-off to landing
  std::string payload = "winch";  ///< "winch" or "gripper": how a package is dropped
  double drop_time_s = 20.0;      ///< hover at a body while the package goes down
  double reload_time_s = 120.0;   ///< on the ground at the base between trips
};

/// Settings of the scan planner (docs/planning.md lists each with unit, default and range).
struct ScanConfig {
  double side_overlap = 0.1;        ///< fraction of the usable footprint width shared by neighbours, [0, 0.9]
  double min_observation_s = db::SaliencyRule{}.min_observation_s;  ///< the saliency rule's, guaranteed (> 0)
  double observation_margin = 0.2;  ///< extra fraction of observation time planned for, [0, 5]
  /// The border of each thermal frame that earns no observation time: the body detector's half
  /// colour window and position margin (db::FrameInset; the mission's detection keys), [0, 50].
  double frame_inset_m = db::FrameInset::inset_m();
  /// The airframe lean the area's edges stay covered under (the footprint moves with it): about
  /// 8 deg holds a 10 m/s wind for the simulated helicopter, [0, 30].
  double lean_margin_deg = 8.0;
  bool extend_lines = false;        ///< fly past the area's edge at line ends and scan faster
                                    ///< (false: end on the edge, scan at the speed the ends need)
  bool shortest_sweeps = false;     ///< per cell, the sweep direction with the shortest sweep
                                    ///< length instead of the shortest flight time
  double raster_m = 1.0;            ///< coverage raster cell, (0, 20]
  double raster_dt_s = 0.05;        ///< coverage raster time step, (0, 1]
  PathPlannerConfig paths;          ///< transits (clearance, planner, seed)
};

/// What a camera on the PTU sees of level ground from the scan height, in the vehicle's track frame.
struct SweepModel {
  double usable_width_m = 0.0;    ///< across-track width of the rectangle every line guarantees
  double lateral_offset_m = 0.0;  ///< centre of that rectangle, left of the track (PTU pan)
  double along_min_m = 0.0;       ///< rectangle's along-track extent relative to the vehicle ...
  double along_max_m = 0.0;       ///< ... (forward positive)
  double line_spacing_m = 0.0;    ///< usable width x (1 - overlap)
  double scan_speed_mps = 0.0;
  double extend_start_m = 0.0;                ///< how far a line starts before the area edge
  double extend_end_m = 0.0;                  ///< how far a line runs past the area edge
  double edge_margin_across_m = 0.0;          ///< how far the lean moves the footprint across the track
  double edge_margin_along_m = 0.0;           ///< ... and along it (both in extend_*_m and the outer lines)
  std::vector<geo::PointEN> footprint_track;  ///< full footprint, x = right_m, y = forward_m
};

/// Throws sar::InputError when the camera does not see the ground below usefully.
[[nodiscard]] SweepModel sweep_model(const geo::Camera& camera, const geo::PtuAngles& ptu,
                                     const geo::CameraMounting& mounting, const VehicleSpec& vehicle,
                                     const ScanConfig& config);

struct ScanProblem {
  ScanProblem(const geo::LocalFrame& local_frame, const geo::Camera& scan_camera)
      : frame(local_frame), camera(scan_camera) {}
  geo::LocalFrame frame;
  geo::MultiPolygon area;    ///< local metres
  geo::MultiPolygon no_fly;  ///< local metres
  std::vector<VehicleSpec> vehicles;
  geo::Camera camera;
  geo::PtuAngles ptu{0.0, -M_PI / 2};  ///< pointing straight down
  geo::CameraMounting mounting;
};

/// One vehicle's part of the scan.
struct VehicleScan {
  std::string vehicle_id;
  Route route;                 ///< home -> scan start -> ... -> scan end -> home, at altitude
  std::size_t scan_start = 0;  ///< index in route.points where the detector goes on (S)
  std::size_t scan_end = 0;    ///< ... and off (E)
  SweepModel sweep;
  double flight_time_s = 0.0;  ///< take-off, route, landing
  double scan_time_s = 0.0;    ///< S -> E
  geo::MultiPolygon assigned;  ///< the part of the area this vehicle covers
  int cells = 0;
  int lines = 0;
};

struct ScanMetrics {
  double route_length_m = 0.0;     ///< all vehicles
  double sweep_length_m = 0.0;     ///< scan lines only
  /// Free area / line spacing: lines covering it edge to edge. Not a lower bound: a footprint
  /// also covers past a line's ends, so many short lines (cells cut by a no-fly zone) can need less.
  double nominal_sweep_m = 0.0;
  double sweep_ratio = 0.0;        ///< sweep_length / nominal_sweep
  double max_flight_time_s = 0.0;  ///< slowest vehicle
  double coverage = 0.0;           ///< fraction of raster cells observed >= min_observation_s
  double min_observation_s = 0.0;  ///< least time any cell of the free area was observed
  double free_area_m2 = 0.0;
  double plan_ms = 0.0;  ///< planning alone (not this evaluation)
};

struct ScanPlan {
  std::vector<VehicleScan> vehicles;
  geo::MultiPolygon free_area;  ///< area minus no-fly zones: what must be covered
  ScanMetrics metrics;
  double sweep_direction_deg = 0.0;  ///< of the split, clockwise from north
};

/// Plans the scan. Throws sar::InputError for an empty free area, a home inside a no-fly zone, a
/// camera that cannot see the ground, or a transit that cannot be flown.
[[nodiscard]] ScanPlan plan_scan(const ScanProblem& problem, const ScanConfig& config = {});

/// Fills plan.metrics' coverage figures by rasterising every vehicle's footprint along its timed
/// route (detector on from S to E); a cell counts when one vehicle alone observed it long enough.
void evaluate_coverage(ScanPlan& plan, const ScanProblem& problem, const ScanConfig& config);

}  // namespace sar::planning
