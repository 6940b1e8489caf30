// Boustrophedon decomposition with Boost.Geometry: slice at vertex heights, merge one-to-one
// neighbours. Slicing at every vertex (not only the critical ones) keeps the code simple; the
// merge step removes the extra cuts again.
#include "decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace bg = boost::geometry;

namespace sar::planning::detail {

geo::PointEN rotate(const geo::PointEN& p, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * p.x() + s * p.y(), -s * p.x() + c * p.y()};
}

geo::Polygon rotate(const geo::Polygon& polygon, double a) {
  geo::Polygon out;
  for (const auto& p : polygon.outer()) out.outer().push_back(rotate(p, a));
  for (const auto& ring : polygon.inners()) {
    out.inners().emplace_back();
    for (const auto& p : ring) out.inners().back().push_back(rotate(p, a));
  }
  return out;  // a rotation keeps orientation and validity
}

geo::MultiPolygon rotate(const geo::MultiPolygon& polygons, double a) {
  geo::MultiPolygon out;
  for (const auto& p : polygons) out.push_back(rotate(p, a));
  return out;
}

bool is_horizontally_monotone(const geo::Polygon& polygon) {
  if (!polygon.inners().empty()) return false;
  const auto& r = polygon.outer();
  std::vector<int> signs;
  for (std::size_t i = 0; i + 1 < r.size(); ++i) {
    const double dy = r[i + 1].y() - r[i].y();
    if (std::abs(dy) > 1e-9) signs.push_back(dy > 0 ? 1 : -1);
  }
  int changes = 0;
  for (std::size_t i = 0; i < signs.size(); ++i)
    if (signs[i] != signs[(i + 1) % signs.size()]) ++changes;
  return changes <= 2;
}

namespace {

struct Piece {
  geo::Polygon polygon;
  std::size_t band;
  double top_lo, top_hi, bottom_lo, bottom_hi;  // x-extent of the edges on the band's lines
};

// x-extent of the polygon's vertices lying on the horizontal line y.
std::pair<double, double> extent_on_line(const geo::Polygon& p, double y, double tol) {
  double lo = 1e300, hi = -1e300;
  for (const auto& q : p.outer())
    if (std::abs(q.y() - y) <= tol) {
      lo = std::min(lo, q.x());
      hi = std::max(hi, q.x());
    }
  return {lo, hi};
}

std::size_t find(std::vector<std::size_t>& parent, std::size_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::vector<geo::Polygon> boustrophedon_cells(const geo::MultiPolygon& region) {
  std::vector<double> ys;
  for (const auto& polygon : region) {
    for (const auto& p : polygon.outer()) ys.push_back(p.y());
    for (const auto& ring : polygon.inners())
      for (const auto& p : ring) ys.push_back(p.y());
  }
  std::sort(ys.begin(), ys.end());
  const double tol = 1e-6;
  ys.erase(std::unique(ys.begin(), ys.end(), [tol](double a, double b) { return b - a < tol * 10; }),
           ys.end());
  geo::Box env;
  bg::envelope(region, env);
  const double x0 = env.min_corner().x() - 1.0, x1 = env.max_corner().x() + 1.0;

  std::vector<Piece> pieces;
  std::vector<std::vector<std::size_t>> by_band(ys.size());
  for (std::size_t k = 0; k + 1 < ys.size(); ++k) {
    geo::MultiPolygon band;
    bg::intersection(region, geo::Box({x0, ys[k]}, {x1, ys[k + 1]}), band);
    for (auto& polygon : band) {
      if (bg::area(polygon) < 1e-6) continue;
      const auto [blo, bhi] = extent_on_line(polygon, ys[k], 1e-6);
      const auto [tlo, thi] = extent_on_line(polygon, ys[k + 1], 1e-6);
      by_band[k].push_back(pieces.size());
      pieces.push_back({std::move(polygon), k, tlo, thi, blo, bhi});
    }
  }
  // Pieces of neighbouring bands touch when their shared edges overlap by a positive length.
  std::vector<std::vector<std::size_t>> up(pieces.size()), down(pieces.size());
  for (std::size_t k = 0; k + 2 < ys.size(); ++k)
    for (std::size_t i : by_band[k])
      for (std::size_t j : by_band[k + 1]) {
        const double overlap =
            std::min(pieces[i].top_hi, pieces[j].bottom_hi) - std::max(pieces[i].top_lo, pieces[j].bottom_lo);
        if (overlap > 1e-6) {
          up[i].push_back(j);
          down[j].push_back(i);
        }
      }
  std::vector<std::size_t> parent(pieces.size());
  std::iota(parent.begin(), parent.end(), 0);
  for (std::size_t i = 0; i < pieces.size(); ++i)
    if (up[i].size() == 1 && down[up[i][0]].size() == 1) parent[find(parent, up[i][0])] = find(parent, i);

  std::vector<std::vector<std::size_t>> groups(pieces.size());
  for (std::size_t i = 0; i < pieces.size(); ++i) groups[find(parent, i)].push_back(i);
  std::vector<geo::Polygon> cells;
  for (const auto& group : groups) {
    if (group.empty()) continue;
    geo::MultiPolygon cell;
    for (std::size_t i : group) {
      geo::MultiPolygon merged;
      bg::union_(cell, pieces[i].polygon, merged);
      cell = std::move(merged);
    }
    for (auto& polygon : cell) {
      geo::Polygon simple;
      bg::simplify(polygon, simple, 1e-6);  // drop the vertices the slicing added on straight edges
      bg::correct(simple);
      cells.push_back(bg::is_valid(simple) ? std::move(simple) : std::move(polygon));
    }
  }
  return cells;
}

}  // namespace sar::planning::detail
