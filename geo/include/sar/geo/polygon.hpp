// Polygons in the local horizontal plane through Boost.Geometry. Points are (x = east_m,
// y = north_m) so that GIS orientation rules hold; outer rings clockwise, holes counter-clockwise,
// closed (Boost's defaults). make_polygon() corrects orientation and checks validity.
#pragma once

#include <Eigen/Core>
#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/geometries/multi_polygon.hpp>
#include <string>
#include <vector>

namespace sar::geo {

using PointEN = boost::geometry::model::d2::point_xy<double>;  ///< x = east_m, y = north_m
using Polygon = boost::geometry::model::polygon<PointEN>;
using MultiPolygon = boost::geometry::model::multi_polygon<Polygon>;
using Box = boost::geometry::model::box<PointEN>;

/// A ring as (north_m, east_m) vertices, closed or not.
using RingNE = std::vector<Eigen::Vector2d>;

/// Builds a valid polygon from an outer ring and holes given as (north, east) vertices. Throws
/// sar::InputError naming `what` and what Boost.Geometry finds wrong (a self-intersection, too few points,
/// NaN, ...).
[[nodiscard]] Polygon make_polygon(const RingNE& outer, const std::vector<RingNE>& holes = {},
                                   const std::string& what = "polygon");

/// @return the reason a polygon is invalid, or empty when it is valid.
[[nodiscard]] std::string invalidity_reason(const Polygon& polygon);
[[nodiscard]] std::string invalidity_reason(const MultiPolygon& polygons);

/// Point in polygon with holes; points on the boundary count as inside.
[[nodiscard]] bool contains(const Polygon& polygon, double north_m, double east_m);
[[nodiscard]] bool contains(const MultiPolygon& polygons, double north_m, double east_m);

[[nodiscard]] double area_m2(const Polygon& polygon);
[[nodiscard]] double area_m2(const MultiPolygon& polygons);
/// Whether two valid, corrected shapes have the same vertices: rings started at another vertex,
/// drawn the other way before correction, holes or parts listed in another order.
[[nodiscard]] bool same_ground(const MultiPolygon& a, const MultiPolygon& b);

[[nodiscard]] MultiPolygon intersection(const Polygon& a, const Polygon& b);
[[nodiscard]] MultiPolygon difference(const Polygon& a, const Polygon& b);
[[nodiscard]] MultiPolygon difference(const MultiPolygon& a, const MultiPolygon& b);
[[nodiscard]] MultiPolygon union_of(const MultiPolygon& a, const Polygon& b);
/// The union of many polygons, pairwise in a balanced tree: n log n merges of small operands
/// where adding one polygon at a time to a growing union costs n^2.
[[nodiscard]] MultiPolygon union_all(const std::vector<Polygon>& polygons);
/// Grows (distance_m > 0) or shrinks (< 0) a polygon with round joins of `points_per_circle`.
[[nodiscard]] MultiPolygon buffer(const Polygon& polygon, double distance_m, int points_per_circle = 32);

[[nodiscard]] Box bounding_box(const Polygon& polygon);

/// @return the outer ring as (north, east) vertices without the closing repeat.
[[nodiscard]] RingNE outer_ring_ne(const Polygon& polygon);

}  // namespace sar::geo
