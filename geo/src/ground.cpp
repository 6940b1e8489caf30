// Ray-ground intersection: Eq. 4 for a plane; marching + bisection for a height grid.
#include <sar/geo/error.hpp>
#include <sar/geo/ground.hpp>
#include <sar/geo/numbers.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sar::geo {
namespace {

GroundHit miss(GroundStatus status, std::string reason) {
  GroundHit hit;
  hit.status = status;
  hit.reason = std::move(reason);
  return hit;
}

bool valid_ray(const Ray& ray) {
  return ray.origin_ned_m.allFinite() && ray.direction_ned.allFinite() && ray.direction_ned.norm() > 1e-12;
}

}  // namespace

GroundHit intersect_plane(const Ray& ray, const Plane& plane, double max_range_m) {
  if (!valid_ray(ray) || !plane.point_ned_m.allFinite() || !plane.normal_ned.allFinite())
    return miss(GroundStatus::invalid_input, "ray or plane holds NaN or a zero direction");
  const Eigen::Vector3d dir = ray.direction_ned.normalized();
  const Eigen::Vector3d n = plane.normal_ned.normalized();
  const double along = dir.dot(n);
  const double offset = (plane.point_ned_m - ray.origin_ned_m).dot(n);
  if (std::abs(along) < 1e-12) return miss(GroundStatus::parallel, "the ray runs parallel to the ground");
  const double t = offset / along;
  if (t < 0.0) return miss(GroundStatus::away, "the ray points away from the ground (above the horizon)");
  if (t > max_range_m)
    return miss(GroundStatus::beyond_range, "the ray meets the ground " + std::to_string(t) +
                                                " m away, beyond the maximum range of " +
                                                format_number(max_range_m) + " m");
  GroundHit hit;
  hit.status = GroundStatus::ok;
  hit.range_m = t;
  hit.point_ned_m = ray.origin_ned_m + t * dir;
  return hit;
}

TerrainGrid::TerrainGrid(Eigen::Vector2d south_west_ne_m, double spacing_m, int rows, int cols,
                         std::vector<double> heights_up_m, Holes holes)
    : sw_ne_m_(south_west_ne_m), spacing_m_(spacing_m), rows_(rows), cols_(cols), up_m_(std::move(heights_up_m)) {
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) throw InputError("terrain.spacing_m: must be positive");
  if (!south_west_ne_m.allFinite()) throw InputError("terrain: the south-west corner is not finite");
  if (rows < 2 || cols < 2) throw InputError("terrain: needs at least 2 x 2 posts");
  if (up_m_.size() != static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols))
    throw InputError("terrain.heights: expected rows * cols = " + std::to_string(rows * cols) + " values, got " +
                     std::to_string(up_m_.size()));
  min_up_m_ = std::numeric_limits<double>::infinity();
  max_up_m_ = -min_up_m_;
  for (std::size_t i = 0; i < up_m_.size(); ++i) {
    if (std::isnan(up_m_[i]) && holes == Holes::allowed) continue;
    if (!std::isfinite(up_m_[i])) throw InputError("terrain.heights[" + std::to_string(i) + "]: not finite");
    min_up_m_ = std::min(min_up_m_, up_m_[i]);
    max_up_m_ = std::max(max_up_m_, up_m_[i]);
  }
  if (!std::isfinite(min_up_m_)) throw InputError("terrain: no post holds a height");
}

bool TerrainGrid::contains(double north_m, double east_m) const {
  const double r = (north_m - sw_ne_m_.x()) / spacing_m_;
  const double c = (east_m - sw_ne_m_.y()) / spacing_m_;
  return r >= 0.0 && c >= 0.0 && r <= rows_ - 1 && c <= cols_ - 1;
}

double TerrainGrid::height_up_m(double north_m, double east_m) const {
  if (!contains(north_m, east_m)) return std::nan("");
  const double r = (north_m - sw_ne_m_.x()) / spacing_m_;
  const double c = (east_m - sw_ne_m_.y()) / spacing_m_;
  const int r0 = std::min(static_cast<int>(r), rows_ - 2);
  const int c0 = std::min(static_cast<int>(c), cols_ - 2);
  const double fr = r - r0, fc = c - c0;
  auto at = [&](int i, int j) { return up_m_[static_cast<std::size_t>(i) * cols_ + j]; };
  return (1 - fr) * ((1 - fc) * at(r0, c0) + fc * at(r0, c0 + 1)) +
         fr * ((1 - fc) * at(r0 + 1, c0) + fc * at(r0 + 1, c0 + 1));
}

Eigen::Vector2d TerrainGrid::north_east_corner_m() const {
  return sw_ne_m_ + spacing_m_ * Eigen::Vector2d(rows_ - 1, cols_ - 1);
}

namespace {

// The posts within `margin_m` of the leg, row by row: on a row's line the points that close to a
// segment are one interval (the segment widened by a disk is convex), the union of what the two end
// disks and the strip between them cut.
void posts_beside(const TerrainGrid& terrain, const Eigen::Vector3d& a_ned_m, const Eigen::Vector3d& b_ned_m,
                  double margin_m, Clearance& out) {
  const double s = terrain.spacing_m();
  const Eigen::Vector2d sw = terrain.south_west_corner_m();
  const Eigen::Vector2d a = a_ned_m.head<2>(), d = b_ned_m.head<2>() - a;
  const double length_m = d.norm();
  // Indices are clipped in double before the cast: a leg far off the grid overflows nothing.
  auto index = [](double x, int size) { return static_cast<int>(std::clamp(x, -1.0, size + 1.0)); };
  const int first_row =
      std::max(0, index(std::ceil((std::min(a.x(), a.x() + d.x()) - margin_m - sw.x()) / s), terrain.rows()));
  const int last_row =
      std::min(terrain.rows() - 1,
               index(std::floor((std::max(a.x(), a.x() + d.x()) + margin_m - sw.x()) / s), terrain.rows()));
  auto up_at = [&](double t) {
    return -(a_ned_m.z() + std::clamp(t, 0.0, 1.0) * (b_ned_m.z() - a_ned_m.z()));
  };
  for (int i = first_row; i <= last_row; ++i) {
    const double north_m = sw.x() + s * i;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Eigen::Vector2d& end : {a, Eigen::Vector2d(a + d)}) {  // the two end disks
      const double dn = north_m - end.x(), half = margin_m * margin_m - dn * dn;
      if (half < 0) continue;
      lo = std::min(lo, end.y() - std::sqrt(half));
      hi = std::max(hi, end.y() + std::sqrt(half));
    }
    if (length_m > 0) {  // the strip: |cross(u, p - a)| <= margin and 0 <= dot(u, p - a) <= length
      const Eigen::Vector2d u = d / length_m;
      double e_lo = -std::numeric_limits<double>::infinity(), e_hi = -e_lo;
      // Each bound is linear in east: k * east + c within [low, high].
      auto clip = [&](double k, double c, double low, double high) {
        if (std::abs(k) < 1e-12) {
          if (c < low || c > high) e_lo = 1, e_hi = 0;
          return;
        }
        const double x = (low - c) / k, y = (high - c) / k;
        e_lo = std::max(e_lo, std::min(x, y));
        e_hi = std::min(e_hi, std::max(x, y));
      };
      const double dn = north_m - a.x();
      // cross(u, p - a) = u.x * (east - a.y) - u.y * dn;  dot(u, p - a) = u.x * dn + u.y * (east - a.y)
      clip(u.x(), -u.x() * a.y() - u.y() * dn, -margin_m, margin_m);
      clip(u.y(), u.x() * dn - u.y() * a.y(), 0.0, length_m);
      if (e_lo <= e_hi) lo = std::min(lo, e_lo), hi = std::max(hi, e_hi);
    }
    if (!(lo <= hi)) continue;
    const int first_col = std::max(0, index(std::ceil((lo - sw.y()) / s), terrain.cols()));
    const int last_col = std::min(terrain.cols() - 1, index(std::floor((hi - sw.y()) / s), terrain.cols()));
    for (int j = first_col; j <= last_col; ++j) {
      const double post = terrain.post_up_m(i, j);
      if (std::isnan(post)) continue;
      // The leg's lowest height within the margin of the post's projection on it.
      const Eigen::Vector2d p(north_m, sw.y() + s * j);
      const bool along = length_m > 1e-9;  // a leg of no length is a point
      const double t = along ? (p - a).dot(d / length_m) / length_m : 0.0;
      const double reach = along ? margin_m / length_m : 0.0;
      const double clearance_m = std::min(up_at(t - reach), up_at(t + reach)) - post;
      if (clearance_m >= out.clearance_m) continue;
      out.clearance_m = clearance_m;
      out.post_ne_m = p;
    }
  }
}

}  // namespace

Clearance clearance_over_posts(const TerrainGrid& terrain, const Eigen::Vector3d& a_ned_m,
                               const Eigen::Vector3d& b_ned_m, double margin_m) {
  Clearance out;
  if (!a_ned_m.allFinite() || !b_ned_m.allFinite() || !std::isfinite(margin_m) || margin_m < 0)
    return {std::nan(""), Eigen::Vector2d::Zero()};
  if (margin_m > 0) posts_beside(terrain, a_ned_m, b_ned_m, margin_m, out);
  // Grid coordinates (row along north, column along east) and the part of the leg over the grid.
  const double s = terrain.spacing_m();
  const Eigen::Vector2d sw = terrain.south_west_corner_m();
  const Eigen::Vector2d a = (a_ned_m.head<2>() - sw) / s, d = (b_ned_m.head<2>() - a_ned_m.head<2>()) / s;
  const Eigen::Vector2d hi(terrain.rows() - 1, terrain.cols() - 1);
  double t0 = 0.0, t1 = 1.0;
  for (int axis = 0; axis < 2; ++axis) {
    if (std::abs(d[axis]) < 1e-12) {
      if (a[axis] < 0.0 || a[axis] > hi[axis]) return out;
      continue;
    }
    const double u = -a[axis] / d[axis], v = (hi[axis] - a[axis]) / d[axis];
    t0 = std::max(t0, std::min(u, v));
    t1 = std::min(t1, std::max(u, v));
  }
  if (t0 > t1) return out;
  auto up_at = [&](double t) { return -(a_ned_m.z() + t * (b_ned_m.z() - a_ned_m.z())); };
  // The cell a leg starts in: on a grid line, the one it heads into (a leg and its reverse agree).
  auto cell_of = [&](double x, double dx, int last) {
    return std::clamp(static_cast<int>(dx < 0 ? std::ceil(x) - 1 : std::floor(x)), 0, last - 1);
  };
  auto visit = [&](int r, int c, double ta, double tb) {
    const double lowest_up_m = std::min(up_at(ta), up_at(tb));
    for (int i = r; i <= r + 1; ++i)
      for (int j = c; j <= c + 1; ++j) {
        const double post = terrain.post_up_m(i, j);
        if (std::isnan(post) || lowest_up_m - post >= out.clearance_m) continue;
        out.clearance_m = lowest_up_m - post;
        out.post_ne_m = sw + s * Eigen::Vector2d(i, j);
      }
  };
  // Walk the cells in order (Amanatides and Woo): each step crosses one row or column line.
  const Eigen::Vector2d start = a + t0 * d;
  int r = cell_of(start.x(), d.x(), terrain.rows() - 1), c = cell_of(start.y(), d.y(), terrain.cols() - 1);
  auto next_line = [&](double x, double dx, int cell) {
    if (std::abs(dx) < 1e-12) return std::numeric_limits<double>::infinity();
    return ((dx > 0 ? cell + 1 : cell) - x) / dx;
  };
  double t = t0;
  while (true) {
    const double tr = next_line(a.x(), d.x(), r), tc = next_line(a.y(), d.y(), c);
    const double t_exit = std::min({tr, tc, t1});
    visit(r, c, t, t_exit);
    if (t_exit >= t1) break;
    if (tr <= tc) r += d.x() > 0 ? 1 : -1;
    if (tc <= tr) c += d.y() > 0 ? 1 : -1;
    if (r < 0 || c < 0 || r > terrain.rows() - 2 || c > terrain.cols() - 2) break;
    t = t_exit;
  }
  return out;
}

GroundHit intersect_terrain(const Ray& ray, const TerrainGrid& terrain, double max_range_m, double tolerance_m) {
  if (!valid_ray(ray)) return miss(GroundStatus::invalid_input, "ray holds NaN or a zero direction");
  const Eigen::Vector3d dir = ray.direction_ned.normalized();
  const double up0 = -ray.origin_ned_m.z();
  if (dir.z() <= 0.0 && up0 >= terrain.max_height_up_m())
    return miss(GroundStatus::away, "the ray points away from the ground (above the horizon)");
  // The part of the ray that can meet the ground: inside the grid's rectangle, below its highest
  // post and within range (slabs on north and east; the start skips the air above every post).
  double t_lo = 0.0, t_hi = max_range_m;
  if (dir.z() > 0.0) t_lo = std::max(t_lo, (up0 - terrain.max_height_up_m()) / dir.z());
  const Eigen::Vector2d lo = terrain.south_west_corner_m(), hi = terrain.north_east_corner_m();
  for (int axis = 0; axis < 2; ++axis) {
    const double o = ray.origin_ned_m[axis], d = dir[axis];
    if (std::abs(d) < 1e-15) {
      if (o < lo[axis] || o > hi[axis])
        return miss(GroundStatus::outside_terrain, "the ray runs outside the terrain grid");
      continue;
    }
    const double a = (lo[axis] - o) / d, b = (hi[axis] - o) / d;
    t_lo = std::max(t_lo, std::min(a, b));
    t_hi = std::min(t_hi, std::max(a, b));
  }
  if (t_lo > t_hi) {
    if (t_lo >= max_range_m)
      return miss(GroundStatus::beyond_range,
                  "the ray does not meet the terrain within " + format_number(max_range_m) + " m");
    return miss(GroundStatus::outside_terrain, "the ray misses the terrain grid");
  }
  // Height above the terrain along the ray; positive while the ray is above ground.
  auto clearance = [&](double t) {
    const Eigen::Vector3d p = ray.origin_ned_m + t * dir;
    const Eigen::Vector2d q = p.head<2>().cwiseMax(lo).cwiseMin(hi);  // the slab ends, rounded
    return -p.z() - terrain.height_up_m(q.x(), q.y());
  };
  const double start = clearance(t_lo);
  if (std::isnan(start)) return miss(GroundStatus::outside_terrain, "the ray meets a hole (no data) in the terrain");
  if (start < 0.0) {
    if (t_lo == 0.0) return miss(GroundStatus::invalid_input, "the ray starts below the terrain");
    return miss(GroundStatus::outside_terrain, "the ray enters the terrain grid below its surface (at its edge)");
  }

  const double step_m = 0.5 * terrain.spacing_m();
  double t_prev = t_lo;
  for (double t = t_lo + step_m;; t += step_m) {
    const double t_now = std::min(t, t_hi);
    const double c = clearance(t_now);
    if (std::isnan(c)) return miss(GroundStatus::outside_terrain, "the ray meets a hole (no data) in the terrain");
    if (c <= 0.0) {
      double lo_t = t_prev, hi_t = t_now;  // clearance(lo_t) > 0 >= clearance(hi_t)
      while (hi_t - lo_t > tolerance_m) {
        const double mid = 0.5 * (lo_t + hi_t);
        const double cm = clearance(mid);
        if (std::isnan(cm)) return miss(GroundStatus::outside_terrain, "the ray meets a hole (no data) in the terrain");
        (cm > 0.0 ? lo_t : hi_t) = mid;
      }
      GroundHit hit;
      hit.status = GroundStatus::ok;
      hit.range_m = 0.5 * (lo_t + hi_t);
      hit.point_ned_m = ray.origin_ned_m + hit.range_m * dir;
      return hit;
    }
    if (t_now >= t_hi) {
      if (t_hi >= max_range_m)
        return miss(GroundStatus::beyond_range,
                    "the ray does not meet the terrain within " + format_number(max_range_m) + " m");
      return miss(GroundStatus::outside_terrain, "the ray leaves the terrain grid before meeting it");
    }
    t_prev = t_now;
  }
}

}  // namespace sar::geo
