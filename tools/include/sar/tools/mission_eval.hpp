// A finished mission against the truth: confirmed bodies of merged.sqlite matched to truth.geojson
// within a radius, geolocation error statistics, and the two pictures (the paper's Fig. 6 scatter
// of errors and Fig. 8 map). Used by `sar mission run` and recomputed by `sar eval mission OUTDIR`.
#pragma once

#include <CLI/CLI.hpp>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sar::tools {

struct TruthPoint {
  std::string id;
  double north_m = 0, east_m = 0;
};

struct Match {
  int truth = -1;     ///< index into truth, -1: a false positive
  int estimate = -1;  ///< index into estimates, -1: missed
  double error_north_m = 0, error_east_m = 0;
};

/// One-to-one matching, closest pairs first, within radius_m.
[[nodiscard]] std::vector<Match> match_bodies(const std::vector<TruthPoint>& truth,
                                              const std::vector<TruthPoint>& estimates, double radius_m);

/// Error statistics of the matched pairs: mean_m, median_m, p95_m, max_m (of |error|), bias_north_m,
/// bias_east_m (mean error), spread_m (root of the summed variances about the bias), n.
[[nodiscard]] nlohmann::json geolocation_stats(const std::vector<Match>& matches);

/// Reads OUTDIR/{merged.sqlite, truth.geojson, scan-routes.geojson, search-area.geojson,
/// excluded.geojson}; writes OUTDIR/map.png and OUTDIR/errors.png. Returns bodies_truth,
/// true_positives, false_positives, missed, geolocation {...}, bodies [...].
[[nodiscard]] nlohmann::json evaluate_mission(const std::filesystem::path& outdir, double match_radius_m = 5.0);

/// `sar eval mission OUTDIR`: recomputes the evaluation and updates report.json.
void add_eval_mission_command(CLI::App& eval, std::function<int()>& action);

}  // namespace sar::tools
