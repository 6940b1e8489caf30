// Boustrophedon cell decomposition (internal to the scan planner).
#pragma once

#include <vector>

#include "sar/geo/polygon.hpp"

namespace sar::planning::detail {

/// Rotates into a frame whose +x axis points along `angle_rad` (counter-clockwise from east):
/// u = x cos + y sin, v = -x sin + y cos. rotate(rotate(p, a), -a) == p.
[[nodiscard]] geo::MultiPolygon rotate(const geo::MultiPolygon& polygons, double angle_rad);
[[nodiscard]] geo::Polygon rotate(const geo::Polygon& polygon, double angle_rad);
[[nodiscard]] geo::PointEN rotate(const geo::PointEN& p, double angle_rad);

/// Cells of a region (already rotated) such that every horizontal line meets a cell in at most
/// one interval: the region is cut at every vertex height and neighbouring trapezoids are merged
/// wherever the connectivity of the horizontal cross-section does not change.
[[nodiscard]] std::vector<geo::Polygon> boustrophedon_cells(const geo::MultiPolygon& region);

/// Every horizontal line meets the polygon in at most one interval.
[[nodiscard]] bool is_horizontally_monotone(const geo::Polygon& polygon);

}  // namespace sar::planning::detail
