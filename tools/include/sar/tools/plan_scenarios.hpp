// Planning scenarios shared by `sar bench plan` and the planning tests, and the exact shortest
// path around polygons (visibility graph) the delivery legs are measured against.
#pragma once

#include <sar/planning/delivery.hpp>
#include <sar/planning/scan.hpp>

#include <nlohmann/json.hpp>

#include <memory>
#include <vector>

namespace sar::tools {

/// PAL 768 x 576 with a 50 deg horizontal field of view, no distortion (the paper's camera).
[[nodiscard]] geo::Camera pal_camera();

/// The paper's experiment: a 290 x 185 m area, two helicopters at 50 m from H1/H2 south of it.
[[nodiscard]] planning::ScanProblem paper_scan_problem();

/// A concave (U-shaped, one slanted side) area with 3 holes, 5 no-fly zones (inside, across the
/// edge and between a home and the area) and 3 helicopters.
[[nodiscard]] planning::ScanProblem complex_scan_problem();

/// 11 bodies among 20 no-fly polygons, 2 vehicles of 3 packages each, base in a corner.
[[nodiscard]] planning::DeliveryProblem delivery_problem(unsigned seed = 7);

/// Polygons as a GeoJSON FeatureCollection (for writing test inputs), each of properties.kind
/// `kind` when one is given ("no_fly" for no-fly zones; none for a search area).
[[nodiscard]] nlohmann::json polygons_geojson(const geo::MultiPolygon& polygons, const geo::LocalFrame& frame,
                                              const std::string& kind = "");
/// Vehicles as vehicles.json.
[[nodiscard]] nlohmann::json vehicles_json(const std::vector<planning::VehicleSpec>& vehicles);

/// Exact shortest paths among polygonal obstacles: Dijkstra on the visibility graph of the
/// obstacles' vertices (paths may touch boundaries, never cross interiors).
class VisibilityGraph {
 public:
  explicit VisibilityGraph(const geo::MultiPolygon& obstacles);
  ~VisibilityGraph();
  /// @return the shortest collision-free length, or infinity when there is none.
  [[nodiscard]] double shortest_m(const geo::PointEN& from, const geo::PointEN& to) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sar::tools
