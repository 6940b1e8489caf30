// The pictures a run leaves for people: the map (the paper's Fig. 8) and the errors' scatter
// (Fig. 6), drawn from the run's output folder.
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/report/map_picture.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace sar::report {
namespace {

namespace fs = std::filesystem;

struct Picture {  // local metres -> pixels of a north-up image
  double min_n, min_e, max_n, max_e, px_per_m;
  cv::Mat img;
  cv::Point at(double n, double e) const {
    return {static_cast<int>(std::lround((e - min_e) * px_per_m)), static_cast<int>(std::lround((max_n - n) * px_per_m))};
  }
};

std::vector<std::vector<cv::Point>> rings(const geo::MultiPolygon& mp, const Picture& p) {
  std::vector<std::vector<cv::Point>> out;
  for (const auto& poly : mp) {
    std::vector<cv::Point> r;
    for (const auto& q : poly.outer()) r.push_back(p.at(q.y(), q.x()));
    out.push_back(r);
    for (const auto& hole : poly.inners()) {
      std::vector<cv::Point> h;
      for (const auto& q : hole) h.push_back(p.at(q.y(), q.x()));
      out.push_back(h);
    }
  }
  return out;
}

nlohmann::json read_json(const fs::path& file) { return geo::parse_json(geo::read_text_file(file), file.string()); }

}  // namespace

void draw_map(const fs::path& outdir, const db::Database& map, const MapMarks& marks) {
  const bool has_truth = marks.has_truth;
  const auto& truth = marks.truth;
  const geo::LocalFrame& frame = map.frame();
  geo::MultiPolygon area, excluded, covered;
  if (fs::exists(outdir / "search-area.geojson"))
    for (auto& f : geo::read_polygon_features(outdir / "search-area.geojson", frame)) area.insert(area.end(), f.shape.begin(), f.shape.end());
  if (fs::exists(outdir / "excluded.geojson"))
    for (auto& f : geo::read_polygon_features(outdir / "excluded.geojson", frame))
      excluded.insert(excluded.end(), f.shape.begin(), f.shape.end());
  std::vector<std::pair<std::string, std::vector<Eigen::Vector2d>>> routes;  // kind, (north, east)
  auto read_lines = [&](const fs::path& file) {
    // Held in a local: a range-for over a member of a temporary reads freed memory (ASan found it).
    const nlohmann::json doc = fs::exists(file) ? read_json(file) : nlohmann::json::object();
    if (!doc.contains("features")) return;
    for (const auto& f : doc["features"]) {
      if (f["geometry"]["type"] != "LineString") continue;
      std::vector<Eigen::Vector2d> line;
      for (const auto& c : f["geometry"]["coordinates"]) {
        const Eigen::Vector3d ned = frame.to_ned({c[1].get<double>(), c[0].get<double>(), frame.origin().alt_m});
        line.emplace_back(ned.x(), ned.y());
      }
      routes.emplace_back(f["properties"].value("kind", ""), line);
    }
  };
  read_lines(outdir / "scan-routes.geojson");
  const bool planned = !routes.empty();
  if (!planned) read_lines(outdir / "track.geojson");  // a replayed flight: the track it flew
  if (fs::exists(outdir / "track.geojson")) {
    const nlohmann::json doc = read_json(outdir / "track.geojson");
    for (const auto& f : doc.value("features", nlohmann::json::array())) {
      if (f["properties"].value("kind", "") != "covered") continue;
      for (auto& c : geo::parse_polygon_features(f.dump(), (outdir / "track.geojson").string(), frame))
        covered.insert(covered.end(), c.shape.begin(), c.shape.end());
    }
  }
  Picture p{1e9, 1e9, -1e9, -1e9, 3.0, {}};
  auto grow = [&](double n, double e) {
    p.min_n = std::min(p.min_n, n - 15);
    p.max_n = std::max(p.max_n, n + 15);
    p.min_e = std::min(p.min_e, e - 15);
    p.max_e = std::max(p.max_e, e + 15);
  };
  for (const auto& mp : {&area, &covered})
    for (const auto& poly : *mp)
      for (const auto& q : poly.outer()) grow(q.y(), q.x());
  for (const auto& [_, line] : routes)
    for (const auto& q : line) grow(q.x(), q.y());
  for (const auto& t : truth) grow(t.north_m, t.east_m);
  for (const auto& l : marks.confirmed) grow(l.north_m, l.east_m);
  if (p.min_n > p.max_n) return;
  // About 1400 px across whatever the extent (a picture of a wide area is coarser, never huge).
  p.px_per_m = std::min(6.0, 1400.0 / std::max({p.max_n - p.min_n, p.max_e - p.min_e, 1.0}));
  p.img = cv::Mat(static_cast<int>((p.max_n - p.min_n) * p.px_per_m) + 1, static_cast<int>((p.max_e - p.min_e) * p.px_per_m) + 1,
                  CV_8UC3, cv::Scalar(245, 245, 245));
  cv::Mat shade = p.img.clone();
  cv::fillPoly(shade, rings(covered, p), cv::Scalar(235, 215, 190));
  cv::addWeighted(shade, 0.7, p.img, 0.3, 0, p.img);
  cv::polylines(p.img, rings(area, p), true, cv::Scalar(60, 60, 60), 2, cv::LINE_AA);
  shade = p.img.clone();
  cv::fillPoly(shade, rings(excluded, p), cv::Scalar(200, 170, 140));
  cv::addWeighted(shade, 0.6, p.img, 0.4, 0, p.img);
  const cv::Scalar colours[] = {{200, 120, 30}, {30, 140, 220}, {120, 60, 160}, {40, 160, 40}};
  for (std::size_t r = 0; r < routes.size(); ++r) {
    std::vector<cv::Point> pts;
    for (const auto& q : routes[r].second) pts.push_back(p.at(q.x(), q.y()));
    const bool sweep = routes[r].first == "sweep" || routes[r].first == "connect" || routes[r].first == "track";
    cv::polylines(p.img, pts, false, colours[r % 4], sweep ? 2 : 1, cv::LINE_AA);
  }
  for (const auto& t : truth) cv::circle(p.img, p.at(t.north_m, t.east_m), 6, cv::Scalar(0, 150, 0), 2, cv::LINE_AA);
  for (std::size_t k = 0; k < marks.confirmed.size(); ++k) {
    const auto& l = marks.confirmed[k];
    const cv::Point c = p.at(l.north_m, l.east_m);
    const int matched = k < marks.confirmed_truth.size() ? marks.confirmed_truth[k] : -1;
    if (has_truth && matched < 0) {
      cv::drawMarker(p.img, c, cv::Scalar(0, 0, 230), cv::MARKER_TILTED_CROSS, 14, 2);
    } else {
      cv::drawMarker(p.img, c, cv::Scalar(0, 0, 0), cv::MARKER_CROSS, 10, 2);
    }
    // Its 95 % error ellipse (azimuth from north, clockwise; the picture is north up).
    const db::ErrorEllipse el = l.error_ellipse_95();
    const int a = std::max(1, static_cast<int>(el.semi_major_m * p.px_per_m)),
              b = std::max(1, static_cast<int>(el.semi_minor_m * p.px_per_m));
    cv::ellipse(p.img, c, {a, b}, el.major_azimuth_deg - 90.0, 0, 360, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
    if (!has_truth)
      cv::putText(p.img, std::to_string(l.id), c + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
  }
  for (const int i : marks.missed_truth) {
    const auto& t = truth.at(static_cast<std::size_t>(i));
    cv::circle(p.img, p.at(t.north_m, t.east_m), 12, cv::Scalar(0, 0, 230), 2, cv::LINE_AA);
  }
  const std::string legend = has_truth ? "o truth  + estimate  x false positive  (O) missed   "
                                       : "+ confirmed body (id) with its 95% ellipse   ";
  cv::putText(p.img, legend + (planned ? "routes" : "tracks") + " per vehicle, covered and excluded ground shaded",
              {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::imwrite((outdir / "map.png").string(), p.img);
}

void draw_errors(const fs::path& outdir, const std::vector<std::pair<double, double>>& errors_ne_m) {
  const int size = 600;
  const double px_per_m = size / 12.0;  // +-6 m
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Point c(size / 2, size / 2);
  for (int r = 1; r <= 5; ++r) {
    cv::circle(img, c, static_cast<int>(r * px_per_m), cv::Scalar(210, 210, 210), 1, cv::LINE_AA);
    cv::putText(img, std::to_string(r) + " m", c + cv::Point(static_cast<int>(r * px_per_m) + 2, -3),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(120, 120, 120));
  }
  cv::line(img, {0, c.y}, {size, c.y}, cv::Scalar(180, 180, 180));
  cv::line(img, {c.x, 0}, {c.x, size}, cv::Scalar(180, 180, 180));
  for (const auto& [n, e] : errors_ne_m)
    cv::circle(img, c + cv::Point(static_cast<int>(e * px_per_m), static_cast<int>(-n * px_per_m)), 5,
               cv::Scalar(200, 60, 20), cv::FILLED, cv::LINE_AA);
  cv::putText(img, "geolocation error: east right, north up", {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::imwrite((outdir / "errors.png").string(), img);
}

MapMarks confirmed_only(const db::Database& map) {
  MapMarks m;
  m.confirmed = map.locations(db::LocationStatus::confirmed);
  m.confirmed_truth.assign(m.confirmed.size(), -1);
  return m;
}

}  // namespace sar::report
