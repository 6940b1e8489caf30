// Mission evaluation against the truth, and its pictures.
#include <sar/db/database.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/report/map_picture.hpp>
#include <sar/tools/commands.hpp>
#include <sar/tools/mission_eval.hpp>

#include <boost/geometry.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <set>

namespace sar::tools {
namespace {

namespace fs = std::filesystem;

// A missed body with a confirmed location within this many match radii: found, but placed too far.
constexpr double kDetectedRadiusFactor = 2.0;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

nlohmann::json read_json(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(file.string() + ": missing (is this a mission output directory?)");
  return geo::parse_json(geo::read_text_file(file), file.string());
}

}  // namespace

std::vector<Match> match_bodies(const std::vector<TruthPoint>& truth, const std::vector<TruthPoint>& est,
                                double radius_m) {
  struct Pair {
    double d;
    int t, e;
  };
  std::vector<Pair> pairs;
  for (std::size_t t = 0; t < truth.size(); ++t)
    for (std::size_t e = 0; e < est.size(); ++e) {
      const double d = std::hypot(est[e].north_m - truth[t].north_m, est[e].east_m - truth[t].east_m);
      if (d <= radius_m) pairs.push_back({d, static_cast<int>(t), static_cast<int>(e)});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  std::vector<bool> t_used(truth.size()), e_used(est.size());
  std::vector<Match> out;
  for (const auto& p : pairs) {
    if (t_used[static_cast<std::size_t>(p.t)] || e_used[static_cast<std::size_t>(p.e)]) continue;
    t_used[static_cast<std::size_t>(p.t)] = e_used[static_cast<std::size_t>(p.e)] = true;
    const auto& a = truth[static_cast<std::size_t>(p.t)];
    const auto& b = est[static_cast<std::size_t>(p.e)];
    out.push_back({p.t, p.e, b.north_m - a.north_m, b.east_m - a.east_m});
  }
  for (std::size_t t = 0; t < truth.size(); ++t)
    if (!t_used[t]) out.push_back({static_cast<int>(t), -1, 0, 0});
  for (std::size_t e = 0; e < est.size(); ++e)
    if (!e_used[e]) out.push_back({-1, static_cast<int>(e), 0, 0});
  return out;
}

nlohmann::json geolocation_stats(const std::vector<Match>& matches) {
  std::vector<double> d;
  double sn = 0, se = 0;
  for (const auto& m : matches)
    if (m.truth >= 0 && m.estimate >= 0) {
      d.push_back(std::hypot(m.error_north_m, m.error_east_m));
      sn += m.error_north_m;
      se += m.error_east_m;
    }
  nlohmann::json j = {{"n", d.size()}};
  if (d.empty()) {
    for (const char* k : {"mean_m", "median_m", "p95_m", "max_m", "bias_north_m", "bias_east_m", "spread_m"}) j[k] = nullptr;
    return j;
  }
  const double n = static_cast<double>(d.size());
  const double bn = sn / n, be = se / n;
  double var = 0;
  for (const auto& m : matches)
    if (m.truth >= 0 && m.estimate >= 0)
      var += (m.error_north_m - bn) * (m.error_north_m - bn) + (m.error_east_m - be) * (m.error_east_m - be);
  double sum = 0;
  for (double x : d) sum += x;
  j["mean_m"] = sum / n;
  j["median_m"] = percentile(d, 0.5);
  j["p95_m"] = percentile(d, 0.95);
  j["max_m"] = *std::max_element(d.begin(), d.end());
  j["bias_north_m"] = bn;
  j["bias_east_m"] = be;
  j["bias_m"] = std::hypot(bn, be);
  j["spread_m"] = n > 1 ? std::sqrt(var / (n - 1)) : 0.0;
  return j;
}

nlohmann::json evaluate_mission(const fs::path& outdir, double match_radius_m) {
  const fs::path merged = outdir / "merged.sqlite";
  if (!fs::exists(merged)) throw InputError(merged.string() + ": missing (is this a mission output directory?)");
  const db::Database map = db::Database::open_existing(merged, {.read_only = true});
  const geo::LocalFrame& frame = map.frame();
  std::vector<TruthPoint> truth, est;
  std::vector<std::string> kinds;
  for (const geo::PointFeature& p : geo::read_point_features(outdir / "truth.geojson")) {
    const Eigen::Vector3d ned = frame.to_ned({p.lat_deg, p.lon_deg, frame.origin().alt_m});
    truth.push_back({p.id, ned.x(), ned.y()});
    kinds.push_back(p.kind);
  }
  // Only bodies the mission searched for count: inside the search area (its edge too: the file
  // holds positions to 1 cm) and outside the excluded regions (where candidates are dropped by
  // design). A location of a body outside them is that body's, neither found nor false.
  auto shapes = [&](const fs::path& file) {
    geo::MultiPolygon all;
    if (fs::exists(file))
      for (auto& f : geo::read_polygon_features(file, frame))
        all.insert(all.end(), f.shape.begin(), f.shape.end());
    return all;
  };
  const geo::MultiPolygon area = shapes(outdir / "search-area.geojson"),
                          excluded = shapes(outdir / "excluded.geojson");
  auto near = [](const geo::MultiPolygon& m, const TruthPoint& t) {
    return !m.empty() && boost::geometry::distance(geo::PointEN(t.east_m, t.north_m), m) <= 0.05;
  };
  std::vector<bool> searched(truth.size(), true);
  for (std::size_t i = 0; i < truth.size(); ++i)
    searched[i] = (area.empty() || near(area, truth[i])) &&
                  !(!excluded.empty() && geo::contains(excluded, truth[i].north_m, truth[i].east_m));
  const auto confirmed = map.locations(db::LocationStatus::confirmed);
  for (const auto& l : confirmed) est.push_back({std::to_string(l.id), l.north_m, l.east_m});
  std::vector<Match> matches;
  std::vector<std::size_t> outside_estimates;  // locations of bodies not searched for: drawn as neither
  std::vector<report::MapPoint> not_searched;
  std::vector<int> renumbered(truth.size(), -1);
  {
    std::vector<TruthPoint> counted;
    std::vector<std::string> counted_kinds;
    for (std::size_t i = 0; i < truth.size(); ++i)
      if (!searched[i]) not_searched.push_back({truth[i].id, truth[i].north_m, truth[i].east_m});
    for (std::size_t i = 0; i < truth.size(); ++i)
      if (searched[i]) {
        renumbered[i] = static_cast<int>(counted.size());
        counted.push_back(truth[i]);
        counted_kinds.push_back(kinds[i]);
      }
    for (Match m : match_bodies(truth, est, match_radius_m)) {
      if (m.truth >= 0 && !searched[static_cast<std::size_t>(m.truth)]) {
        if (m.estimate >= 0) outside_estimates.push_back(static_cast<std::size_t>(m.estimate));
        continue;
      }
      if (m.truth >= 0) m.truth = renumbered[static_cast<std::size_t>(m.truth)];
      matches.push_back(m);
    }
    truth.swap(counted);
    kinds.swap(counted_kinds);
  }
  // The confirmed locations no body took: what a miss may have been placed as.
  std::vector<TruthPoint> unmatched_est;
  for (const auto& m : matches)
    if (m.truth < 0) unmatched_est.push_back(est[static_cast<std::size_t>(m.estimate)]);
  // The nearest other side of every unmatched point: a miss with a confirmed location just beyond
  // the radius is a position error, not a detection failure, and the report should say which.
  auto nearest = [](const TruthPoint& a, const std::vector<TruthPoint>& others) {
    std::pair<double, int> best{std::numeric_limits<double>::infinity(), -1};
    for (std::size_t i = 0; i < others.size(); ++i)
      best = std::min(best, {std::hypot(others[i].north_m - a.north_m, others[i].east_m - a.east_m), static_cast<int>(i)});
    return best;
  };
  int tp = 0, fp = 0, missed = 0, missed_detected = 0;
  nlohmann::json bodies = nlohmann::json::array(), false_positives = nlohmann::json::array();
  for (const auto& m : matches) {
    if (m.truth >= 0 && m.estimate >= 0) ++tp;
    if (m.truth < 0) {
      ++fp;
      const auto& l = confirmed[static_cast<std::size_t>(m.estimate)];
      nlohmann::json f = {{"location", l.id}, {"north_m", l.north_m}, {"east_m", l.east_m}, {"p_body", l.p_body()},
                          {"nearest_body", nullptr}, {"nearest_body_m", nullptr}};
      if (const auto [d, i] = nearest(est[static_cast<std::size_t>(m.estimate)], truth); i >= 0) {
        f["nearest_body"] = truth[static_cast<std::size_t>(i)].id;
        f["nearest_body_m"] = d;
      }
      false_positives.push_back(f);
    }
    if (m.truth >= 0) {
      const auto& t = truth[static_cast<std::size_t>(m.truth)];
      nlohmann::json b = {{"id", t.id}, {"kind", kinds[static_cast<std::size_t>(m.truth)]}, {"found", m.estimate >= 0}};
      if (m.estimate >= 0) {
        const auto& l = confirmed[static_cast<std::size_t>(m.estimate)];
        b["location"] = l.id;
        b["error_north_m"] = m.error_north_m;
        b["error_east_m"] = m.error_east_m;
        b["error_m"] = std::hypot(m.error_north_m, m.error_east_m);
        b["p_body"] = l.p_body();
        b["t_frame_s"] = l.t_frame_s;
      } else {
        ++missed;
        const auto [d, i] = nearest(t, est);
        b["nearest_location_m"] = i >= 0 ? nlohmann::json(d) : nlohmann::json(nullptr);
        // A position error only when the location near it is no other body's.
        const auto [d_free, i_free] = nearest(t, unmatched_est);
        if (i_free >= 0 && d_free <= kDetectedRadiusFactor * match_radius_m) ++missed_detected;
      }
      bodies.push_back(b);
    }
  }
  std::sort(bodies.begin(), bodies.end(), [](const auto& a, const auto& b) { return a["id"] < b["id"]; });
  report::MapMarks marks;
  marks.has_truth = true;
  for (const auto& t : truth) marks.truth.push_back({t.id, t.north_m, t.east_m});
  marks.confirmed = confirmed;
  marks.confirmed_truth.assign(confirmed.size(), report::MapMarks::kFalsePositive);
  for (const std::size_t k : outside_estimates) marks.confirmed_truth[k] = report::MapMarks::kNotSearched;
  marks.not_searched = not_searched;
  std::vector<std::pair<double, double>> errors_ne;
  for (const auto& m : matches) {
    if (m.estimate >= 0) marks.confirmed_truth[static_cast<std::size_t>(m.estimate)] = m.truth;
    if (m.estimate < 0 && m.truth >= 0) marks.missed_truth.push_back(m.truth);
    if (m.estimate >= 0 && m.truth >= 0) errors_ne.emplace_back(m.error_north_m, m.error_east_m);
  }
  report::draw_map(outdir, map, marks);
  report::draw_errors(outdir, errors_ne);
  return {{"match_radius_m", match_radius_m},
          {"bodies_truth", truth.size()},
          {"true_positives", tp},
          {"false_positives", fp},
          {"missed", missed},
          {"missed_confirmed_nearby", missed_detected},
          {"bodies_not_searched_found", outside_estimates.size()},
          {"geolocation", geolocation_stats(matches)},
          {"bodies", bodies},
          {"false_positive_locations", false_positives}};
}

void add_eval_mission_command(CLI::App& eval, std::function<int()>& action) {
  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = eval.add_subcommand("mission", "Recompute a finished mission's evaluation against the truth");
  cmd->add_option("OUTDIR", *dir, "the mission's output directory")->required();
  cmd->add_flag("--json", *json, "print the evaluation as JSON");
  cmd->callback([&action, dir, json] {
    action = [dir, json] {
      const fs::path out(*dir);
      const nlohmann::json e = evaluate_mission(out);
      nlohmann::json report = fs::exists(out / "report.json") ? read_json(out / "report.json") : nlohmann::json::object();
      for (const auto& [k, v] : e.items()) report[k] = v;
      std::ofstream(out / "report.json") << report.dump(2) << "\n";
      if (*json) {
        std::cout << e.dump(2) << "\n";
      } else {
        const auto& g = e["geolocation"];
        std::printf("%d/%d bodies found, %d false positives, %d missed", e["true_positives"].get<int>(),
                    e["bodies_truth"].get<int>(), e["false_positives"].get<int>(), e["missed"].get<int>());
        if (!g["mean_m"].is_null())
          std::printf("; error mean %.2f m, p95 %.2f m, bias (N %.2f, E %.2f) m, spread %.2f m", g["mean_m"].get<double>(),
                      g["p95_m"].get<double>(), g["bias_north_m"].get<double>(), g["bias_east_m"].get<double>(),
                      g["spread_m"].get<double>());
        std::printf("\n");
      }
      return 0;
    };
  });
}

}  // namespace sar::tools
