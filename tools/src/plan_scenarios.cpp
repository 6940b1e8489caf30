// Scenario builders and the visibility-graph reference for the planners.
#include <sar/tools/plan_scenarios.hpp>
#include <sar/geo/geojson.hpp>

#include <sar/geo/error.hpp>

#include <cmath>
#include <limits>
#include <queue>
#include <random>

namespace bg = boost::geometry;

namespace sar::tools {
namespace {

const geo::Geodetic kOrigin{55.6950, 13.4440, 60.0};  // near the Revinge rescue training field

geo::Polygon box_polygon(double x0, double y0, double x1, double y1) {
  return geo::make_polygon({{y0, x0}, {y1, x0}, {y1, x1}, {y0, x1}});
}

geo::Polygon ring_polygon(const std::vector<geo::PointEN>& pts,
                          const std::vector<std::vector<geo::PointEN>>& holes = {}) {
  geo::RingNE outer;
  for (const auto& p : pts) outer.emplace_back(p.y(), p.x());
  std::vector<geo::RingNE> inner;
  for (const auto& h : holes) {
    inner.emplace_back();
    for (const auto& p : h) inner.back().emplace_back(p.y(), p.x());
  }
  return geo::make_polygon(outer, inner);
}

geo::Geodetic home_at(const geo::LocalFrame& frame, double east, double north) {
  return frame.to_geodetic({north, east, 0.0});
}

planning::VehicleSpec helicopter(const std::string& id, const geo::Geodetic& home) {
  planning::VehicleSpec v;
  v.id = id;
  v.home = home;
  v.altitude_m = 50.0;
  v.max_speed_mps = 10.0;
  v.max_accel_mps2 = 1.5;
  v.max_yaw_rate_dps = 30.0;
  v.endurance_s = 3600.0;  // the paper's RMAX flies for about an hour
  return v;
}

}  // namespace

geo::Camera pal_camera() {
  return geo::Camera(geo::CameraIntrinsics::from_hfov(768, 576, 50.0 * M_PI / 180.0));
}

planning::ScanProblem paper_scan_problem() {
  planning::ScanProblem p(geo::LocalFrame(kOrigin), pal_camera());
  p.area.push_back(box_polygon(0, 0, 290, 185));
  p.vehicles = {helicopter("uav1", home_at(p.frame, 40, -30)),
                helicopter("uav2", home_at(p.frame, 250, -30))};
  return p;
}

planning::ScanProblem complex_scan_problem() {
  planning::ScanProblem p(geo::LocalFrame(kOrigin), pal_camera());
  p.area.push_back(
      ring_polygon({{0, 0}, {0, 500}, {240, 450}, {240, 220}, {560, 220}, {560, 500}, {850, 500}, {800, 0}},
                   {{{80, 80}, {140, 80}, {140, 130}, {80, 130}},
                    {{400, 60}, {460, 60}, {430, 120}},
                    {{650, 300}, {700, 300}, {700, 360}, {650, 360}}}));
  p.no_fly = {box_polygon(300, 120, 340, 180), box_polygon(100, 300, 160, 340),
              box_polygon(760, -40, 840, 40), box_polygon(350, -120, 450, -60),
              box_polygon(620, 400, 700, 440)};
  for (auto& polygon : p.no_fly) bg::correct(polygon);
  p.vehicles = {helicopter("uav1", home_at(p.frame, 150, -150)),
                helicopter("uav2", home_at(p.frame, 400, -150)),
                helicopter("uav3", home_at(p.frame, 650, -150))};
  return p;
}

planning::DeliveryProblem delivery_problem(unsigned seed) {
  planning::DeliveryProblem p;
  p.frame = geo::LocalFrame(kOrigin);
  p.base = {-50.0, -50.0};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    const double cx = 120 + 180.0 * (i % 5) + 20 * (2 * u(rng) - 1);
    const double cy = 120 + 200.0 * (i / 5) + 20 * (2 * u(rng) - 1);
    const double w = 40 + 60 * u(rng), h = 20 + 40 * u(rng), a = M_PI * u(rng);
    std::vector<geo::PointEN> pts;
    const bool triangle = i % 4 == 3;
    const std::vector<std::pair<double, double>> corners =
        triangle ? std::vector<std::pair<double, double>>{{-w / 2, -h / 2}, {w / 2, -h / 2}, {0, h / 2}}
                 : std::vector<std::pair<double, double>>{
                       {-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
    for (const auto& [x, y] : corners)
      pts.push_back({cx + x * std::cos(a) - y * std::sin(a), cy + x * std::sin(a) + y * std::cos(a)});
    p.no_fly.push_back(ring_polygon(pts));
  }
  std::uniform_real_distribution<double> pos(0.0, 950.0);
  while (p.bodies.size() < 11) {
    const geo::PointEN b{pos(rng), pos(rng)};
    bool clear = true;
    for (const auto& polygon : p.no_fly)
      if (bg::distance(b, polygon) < 5.0) clear = false;
    if (!clear) continue;
    planning::DeliveryBody body;
    body.id = "body" + std::to_string(p.bodies.size() + 1);
    body.position = b;
    body.p_body = 0.55 + 0.45 * u(rng);
    body.ellipse_major_m = 2.5;
    body.ellipse_minor_m = 1.5;
    p.bodies.push_back(body);
  }
  for (const char* id : {"uav1", "uav2"}) {
    planning::VehicleSpec v = helicopter(id, p.frame.to_geodetic({p.base.y(), p.base.x(), 0.0}));
    v.altitude_m = 40.0;
    v.packages_per_trip = 3;
    p.vehicles.push_back(v);
  }
  return p;
}

nlohmann::json polygons_geojson(const geo::MultiPolygon& polygons, const geo::LocalFrame& frame, const std::string& kind) {
  nlohmann::json features = nlohmann::json::array();
  for (const auto& polygon : polygons)
    features.push_back({{"type", "Feature"},
                        {"properties", kind.empty() ? nlohmann::json::object() : nlohmann::json{{"kind", kind}}},
                        {"geometry", geo::polygon_geometry({polygon}, frame)}});
  return {{"type", "FeatureCollection"}, {"features", features}};
}

nlohmann::json vehicles_json(const std::vector<planning::VehicleSpec>& vehicles) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& v : vehicles)
    list.push_back({{"id", v.id},
                    {"home", {{"lat", v.home.lat_deg}, {"lon", v.home.lon_deg}, {"alt_m", v.home.alt_m}}},
                    {"altitude_m", v.altitude_m},
                    {"max_speed_mps", v.max_speed_mps},
                    {"max_accel_mps2", v.max_accel_mps2},
                    {"max_yaw_rate_dps", v.max_yaw_rate_dps},
                    {"climb_rate_mps", v.climb_rate_mps},
                    {"packages_per_trip", v.packages_per_trip},
                    {"endurance_s", v.endurance_s},
                    {"payload", v.payload},
                    {"drop_time_s", v.drop_time_s},
                    {"reload_time_s", v.reload_time_s}});
  return {{"vehicles", list}};
}

// ---------------------------------------------------------------------------------------------

struct VisibilityGraph::Impl {
  geo::MultiPolygon obstacles;
  std::vector<geo::Box> boxes;
  std::vector<geo::PointEN> nodes;
  std::vector<std::vector<std::pair<std::size_t, double>>> edges;

  bool visible(const geo::PointEN& a, const geo::PointEN& b) const {
    const bg::model::linestring<geo::PointEN> s{a, b};
    geo::Box box;
    bg::envelope(s, box);
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
      if (!bg::intersects(box, boxes[i]) || !bg::intersects(s, obstacles[i])) continue;
      if (bg::relate(s, obstacles[i], bg::de9im::mask("T********"))) return false;
    }
    return true;
  }
  bool free(const geo::PointEN& p) const {
    for (const auto& o : obstacles)
      if (bg::within(p, o)) return false;
    return true;
  }
};

VisibilityGraph::VisibilityGraph(const geo::MultiPolygon& obstacles) : impl_(std::make_unique<Impl>()) {
  impl_->obstacles = obstacles;
  for (const auto& o : obstacles) {
    geo::Box b;
    bg::envelope(o, b);
    impl_->boxes.push_back(b);
    for (std::size_t i = 0; i + 1 < o.outer().size(); ++i)
      if (impl_->free(o.outer()[i])) impl_->nodes.push_back(o.outer()[i]);
    for (const auto& ring : o.inners())
      for (std::size_t i = 0; i + 1 < ring.size(); ++i) impl_->nodes.push_back(ring[i]);
  }
  const std::size_t n = impl_->nodes.size();
  impl_->edges.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (impl_->visible(impl_->nodes[i], impl_->nodes[j])) {
        const double d = bg::distance(impl_->nodes[i], impl_->nodes[j]);
        impl_->edges[i].emplace_back(j, d);
        impl_->edges[j].emplace_back(i, d);
      }
}

VisibilityGraph::~VisibilityGraph() = default;

double VisibilityGraph::shortest_m(const geo::PointEN& from, const geo::PointEN& to) const {
  const Impl& g = *impl_;
  if (g.visible(from, to)) return bg::distance(from, to);
  const std::size_t n = g.nodes.size(), s = n, t = n + 1;
  std::vector<double> dist(n + 2, std::numeric_limits<double>::infinity());
  std::vector<double> to_goal(n, -1.0);
  for (std::size_t i = 0; i < n; ++i)
    if (g.visible(g.nodes[i], to)) to_goal[i] = bg::distance(g.nodes[i], to);
  using Item = std::pair<double, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[s] = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    if (g.visible(from, g.nodes[i])) {
      dist[i] = bg::distance(from, g.nodes[i]);
      queue.emplace(dist[i], i);
    }
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[i]) continue;
    if (to_goal[i] >= 0 && d + to_goal[i] < dist[t]) dist[t] = d + to_goal[i];
    for (const auto& [j, w] : g.edges[i])
      if (d + w < dist[j]) {
        dist[j] = d + w;
        queue.emplace(dist[j], j);
      }
  }
  return dist[t];
}

}  // namespace sar::tools
