// Polygon operations: thin wrappers so the rest of the project speaks (north, east) and Boost.Geometry
// does the geometry.
#include <sar/geo/error.hpp>
#include <sar/geo/polygon.hpp>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace bg = boost::geometry;

namespace sar::geo {
namespace {

void append_ring(const RingNE& ring, Polygon::ring_type& out, const std::string& what) {
  // A vertex repeated (within a millimetre) is one vertex: a zero-length edge has no direction,
  // and the planner's sweeps and cells went wrong on one.
  constexpr double kSame_m = 1e-3;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    if (!ring[i].allFinite()) throw InputError(what + ": vertex " + std::to_string(i) + " is not finite");
    if (!out.empty() && std::hypot(out.back().x() - ring[i].y(), out.back().y() - ring[i].x()) < kSame_m) continue;
    out.emplace_back(ring[i].y(), ring[i].x());
  }
  if (!out.empty() && !bg::equals(out.front(), out.back())) out.push_back(out.front());
}

}  // namespace

namespace {

std::string reason_of(bg::validity_failure_type failure) {
  // Boost's own text names its segment ids and turn operations: an operator needs what is wrong.
  switch (failure) {
    case bg::no_failure:
      return {};
    case bg::failure_few_points:
      return "a ring has fewer than three distinct points";
    case bg::failure_wrong_topological_dimension:
      return "a ring encloses no area";
    case bg::failure_spikes:
      return "a ring has a spike (it turns back along itself)";
    case bg::failure_duplicate_points:
      return "a ring repeats a point";
    case bg::failure_not_closed:
      return "a ring is not closed";
    case bg::failure_self_intersections:
      return "rings cross or touch (a self-intersection, a hole touching its outer ring or another hole, or "
             "a hole "
             "that is the outer ring again)";
    case bg::failure_wrong_orientation:
      return "a ring runs the wrong way round";
    case bg::failure_interior_rings_outside:
      return "a hole lies outside its outer ring";
    case bg::failure_nested_interior_rings:
      return "a hole lies inside another hole";
    case bg::failure_disconnected_interior:
      return "its holes cut it into pieces";
    case bg::failure_intersecting_interiors:
      return "polygons of it overlap";
    case bg::failure_wrong_corner_order:
      return "a box's corners are in the wrong order";
    case bg::failure_invalid_coordinate:
      return "a coordinate is not finite";
  }
  return "not a valid polygon";
}

}  // namespace

std::string invalidity_reason(const Polygon& polygon) {
  bg::validity_failure_type failure = bg::no_failure;
  bg::is_valid(polygon, failure);
  return reason_of(failure);
}

std::string invalidity_reason(const MultiPolygon& polygons) {
  bg::validity_failure_type failure = bg::no_failure;
  bg::is_valid(polygons, failure);
  return reason_of(failure);
}

Polygon make_polygon(const RingNE& outer, const std::vector<RingNE>& holes, const std::string& what) {
  Polygon p;
  append_ring(outer, p.outer(), what + " outer ring");
  for (std::size_t h = 0; h < holes.size(); ++h) {
    p.inners().emplace_back();
    append_ring(holes[h], p.inners().back(), what + " hole " + std::to_string(h));
  }
  // Check self-intersections before correct(): a bow-tie would otherwise be reported only as
  // "wrong orientation", which tells an operator nothing.
  if (p.outer().size() >= 4 && bg::intersects(p.outer()))
    throw InputError(what + ": invalid polygon: the outer ring has a self-intersection");
  bg::correct(p);
  if (const std::string reason = invalidity_reason(p); !reason.empty())
    throw InputError(what + ": invalid polygon: " + reason);
  return p;
}

bool contains(const Polygon& polygon, double north_m, double east_m) {
  return bg::covered_by(PointEN(east_m, north_m), polygon);
}

bool contains(const MultiPolygon& polygons, double north_m, double east_m) {
  return bg::covered_by(PointEN(east_m, north_m), polygons);
}

double area_m2(const Polygon& polygon) { return bg::area(polygon); }
double area_m2(const MultiPolygon& polygons) { return bg::area(polygons); }
namespace {

// A shape as sorted vertex lists: each ring from its least (east, north) vertex, without the
// closing repeat; a polygon's holes sorted, the polygons sorted. Corrected shapes wind one way.
using Ring = std::vector<std::pair<double, double>>;
using Shape = std::vector<std::vector<Ring>>;

Ring canonical(const Polygon::ring_type& ring) {
  Ring v;
  for (const PointEN& p : ring) v.emplace_back(p.x(), p.y());
  if (v.size() > 1 && v.front() == v.back()) v.pop_back();
  std::rotate(v.begin(), std::min_element(v.begin(), v.end()), v.end());
  return v;
}

Shape canonical(const MultiPolygon& shape) {
  Shape out;
  for (const Polygon& p : shape) {
    std::vector<Ring> rings{canonical(p.outer())};
    for (const auto& hole : p.inners()) rings.push_back(canonical(hole));
    std::sort(rings.begin() + 1, rings.end());
    out.push_back(std::move(rings));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

// Not bg::equals: Boost 1.74 calls two rings of the same vertices started elsewhere unequal once
// their coordinates are some hundred metres from the origin (its edge directions round apart).
bool same_ground(const MultiPolygon& a, const MultiPolygon& b) { return canonical(a) == canonical(b); }

MultiPolygon intersection(const Polygon& a, const Polygon& b) {
  MultiPolygon out;
  bg::intersection(a, b, out);
  return out;
}

MultiPolygon difference(const Polygon& a, const Polygon& b) {
  MultiPolygon out;
  bg::difference(a, b, out);
  return out;
}

MultiPolygon difference(const MultiPolygon& a, const MultiPolygon& b) {
  MultiPolygon out;
  bg::difference(a, b, out);
  return out;
}

MultiPolygon union_all(const std::vector<Polygon>& polygons) {
  std::vector<MultiPolygon> level;
  for (const auto& p : polygons) level.push_back({p});
  if (level.empty()) return {};
  while (level.size() > 1) {
    std::vector<MultiPolygon> next;
    for (std::size_t i = 0; i + 1 < level.size(); i += 2) {
      MultiPolygon joined;
      bg::union_(level[i], level[i + 1], joined);
      next.push_back(std::move(joined));
    }
    if (level.size() % 2 == 1) next.push_back(std::move(level.back()));
    level = std::move(next);
  }
  return level.front();
}

MultiPolygon union_of(const MultiPolygon& a, const Polygon& b) {
  MultiPolygon out;
  bg::union_(a, b, out);
  return out;
}

MultiPolygon buffer(const Polygon& polygon, double distance_m, int points_per_circle) {
  MultiPolygon out;
  bg::buffer(polygon, out, bg::strategy::buffer::distance_symmetric<double>(distance_m),
             bg::strategy::buffer::side_straight(), bg::strategy::buffer::join_round(points_per_circle),
             bg::strategy::buffer::end_round(points_per_circle), bg::strategy::buffer::point_circle(points_per_circle));
  return out;
}

Box bounding_box(const Polygon& polygon) { return bg::return_envelope<Box>(polygon); }

RingNE outer_ring_ne(const Polygon& polygon) {
  RingNE ring;
  const auto& outer = polygon.outer();
  for (std::size_t i = 0; i + 1 < outer.size(); ++i) ring.emplace_back(outer[i].y(), outer[i].x());
  return ring;
}

}  // namespace sar::geo
