// The supply-delivery planner: confirmed bodies -> trips from the base per vehicle, every leg an
// OMPL path around the no-fly zones, assignment and order minimising the time until the last
// body has its package (higher-certainty bodies first among equals).
#pragma once

#include <string>
#include <vector>

#include "sar/geo/geodesy.hpp"
#include "sar/geo/polygon.hpp"
#include "sar/planning/path_planner.hpp"
#include "sar/planning/route.hpp"
#include "sar/planning/scan.hpp"

namespace sar::planning {

/// A confirmed body as the delivery planner needs it.
struct DeliveryBody {
  std::string id;
  geo::PointEN position;         ///< local frame (x = east_m, y = north_m)
  double p_body = 1.0;           ///< certainty from the saliency map
  double ellipse_major_m = 0.0;  ///< 95 % error ellipse semi-axes (0 when unknown)
  double ellipse_minor_m = 0.0;
};

struct DeliveryProblem {
  geo::LocalFrame frame{geo::Geodetic{}};
  geo::PointEN base;  ///< where every trip starts and ends (local frame)
  std::vector<DeliveryBody> bodies;
  geo::MultiPolygon no_fly;           ///< local metres
  std::vector<VehicleSpec> vehicles;  ///< their homes are ignored: they fly from the base
};

struct DeliveryConfig {
  PathPlannerConfig paths;
  double certainty_weight = 1e-3;  ///< tie-break: cost = makespan + weight x sum(p_body x serve time)
  int max_passes = 200;            ///< local-search passes (relocate and swap)
};

/// One trip: base -> bodies -> base.
struct Trip {
  std::vector<std::size_t> bodies;       ///< indices into DeliveryProblem::bodies, in drop order
  Route route;                           ///< at altitude, Delivery segments
  std::vector<std::size_t> drop_points;  ///< index in route.points of each drop
  double start_s = 0.0;                  ///< take-off, from the start of deliveries
  double end_s = 0.0;                    ///< landed at the base
  std::vector<double> served_s;          ///< when each body's package is down
};

struct VehicleDelivery {
  std::string vehicle_id;
  std::vector<Trip> trips;
  double finish_s = 0.0;  ///< last landing
};

struct UnreachableBody {
  std::size_t body = 0;
  std::string reason;
};

struct DeliveryMetrics {
  double makespan_s = 0.0;  ///< the last body served
  double total_length_m = 0.0;
  int served = 0;
  int legs = 0;       ///< distinct point-to-point paths planned
  int ompl_legs = 0;  ///< of which needed OMPL (a straight leg was blocked)
  double plan_ms = 0.0;
};

struct DeliveryPlan {
  std::vector<VehicleDelivery> vehicles;
  std::vector<UnreachableBody> unreachable;  ///< never silently dropped
  DeliveryMetrics metrics;
};

/// Plans the deliveries. Throws sar::InputError for a base inside a no-fly zone or no vehicles.
[[nodiscard]] DeliveryPlan plan_delivery(const DeliveryProblem& problem, const DeliveryConfig& config = {});

}  // namespace sar::planning
