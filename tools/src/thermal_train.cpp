// `sar train thermal`: fits the region model (detection/region_model.hpp) on labelled drone thermal
// images and reports what it does on images it was not trained on (folds of whole flights, or of
// images).
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/tools/commands.hpp>
#include <sar/tools/thermal_eval.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <thread>

namespace sar::tools {
namespace {

enum class FoldsOf { flight, image };

struct TrainThermalOptions {
  std::vector<std::string> images, annotations;
  std::string config_file, out;
  std::string scores_out;  // with folds: CSV of every region's held-out score
  FoldsOf folds_of = FoldsOf::flight;
  double hfov_deg = 32.0;
  int folds = 5;
  int threads = 0;  // 0: one per core
  double negative_share = 1.0;  // of the non-person regions, the share trained on (every k-th)
  // With folds: the written model's threshold is the one that gives this many false candidates per
  // image on the held-out scores (0: the threshold keeping --keep of the training persons). 3: what
  // a search can afford per frame (issue 26).
  double held_out_false_rate = 3.0;
  // With it: when one threshold keeps less than this share of the held-out night persons, the night
  // threshold is lowered to keep it and the day one raised to stay within the rate (0: one threshold).
  double night_recall = 0.92;
  detection::RegionModel::TrainOptions train;
  bool json = false;
};

// Frames of one day-or-night x altitude x angle combination come from one flight and look alike:
// a fold holds whole combinations, so no test frame has a near-twin among the training frames.
std::string flight_of(const HitUavName& n) {
  return std::to_string(n.night) + "_" + std::to_string(static_cast<int>(n.altitude_m)) + "_" +
         std::to_string(static_cast<int>(n.camera_angle_deg));
}

struct Rows {
  cv::Mat features;
  std::vector<int> person;
};

// The training rows among `regions` (DontCare ones are neither: left out).
Rows training_rows(const LabelledRegions& set, const std::function<bool(const LabelledRegions::Region&)>& use,
                   double negative_share) {
  Rows rows;
  // Non-persons outnumber persons about 24 to 1 and the trees train in time linear in the rows:
  // every k-th of them (in file order, so alike on every run) when asked for fewer.
  const auto every = static_cast<std::size_t>(std::max(1.0, std::round(1.0 / negative_share)));
  std::size_t negatives = 0;
  std::vector<int> index;
  for (std::size_t k = 0; k < set.regions.size(); ++k) {
    const auto& g = set.regions[k];
    if (set.feature_row[k] < 0 || !use(g) || (g.persons.empty() && g.dont_care)) continue;
    if (g.persons.empty() && negatives++ % every != 0) continue;
    index.push_back(set.feature_row[k]);
    rows.person.push_back(g.persons.empty() ? 0 : 1);
  }
  rows.features.create(static_cast<int>(index.size()), set.features.cols, CV_32F);
  for (std::size_t i = 0; i < index.size(); ++i) set.features.row(index[i]).copyTo(rows.features.row(static_cast<int>(i)));
  return rows;
}

// A CSV cell as RFC 4180 quotes it: an annotation's class name may hold a comma or a quote.
std::string csv_cell(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + '"';
}

// Per region: a stronger scored region of its image lies within kSameBodyRadius_m, as the
// detector judges a frame (detection::beside_stronger), over the held-out scores.
std::vector<bool> same_body_twice(const LabelledRegions& set, const std::vector<double>& score) {
  std::vector<std::vector<std::size_t>> of_image(set.images.size());
  for (std::size_t k = 0; k < set.regions.size(); ++k)
    if (set.feature_row[k] >= 0) of_image[static_cast<std::size_t>(set.regions[k].image)].push_back(k);
  std::vector<bool> second(set.regions.size(), false);
  for (const auto& regions : of_image) {
    std::vector<const detection::ThermalRegion*> scored;
    std::vector<double> scores;
    for (const std::size_t k : regions) scored.push_back(&set.regions[k].region), scores.push_back(score[k]);
    const std::vector<bool> twice = detection::beside_stronger(scored, scores);
    for (std::size_t i = 0; i < regions.size(); ++i) second[regions[i]] = twice[i];
  }
  return second;
}

// One row per region: which image and flight, where in it (the centre, pixels), which persons or
// other box it lies in, and its held-out score (empty when the filters rejected it), for studying
// thresholds and looking at the errors without refitting.
void write_scores(const std::string& file, const LabelledRegions& set, const std::vector<double>& score,
                  const std::vector<bool>& same_body,
                  const std::function<int(const LabelledRegions::Region&)>& fold) {
  std::ofstream out(file);
  if (!out) throw InputError(file + ": cannot write the held-out scores");
  out << "image,night,altitude_m,camera_angle_deg,image_persons,fold,x_px,y_px,persons,dont_care,other,"
         "score,same_body\n"
      << std::setprecision(17);  // scores round-trip: a score at the threshold stays at it
  for (std::size_t k = 0; k < set.regions.size(); ++k) {
    const auto& g = set.regions[k];
    const auto& image = set.images[static_cast<std::size_t>(g.image)];
    out << image.stem << ',' << image.name.night << ',' << image.name.altitude_m << ','
        << image.name.camera_angle_deg << ',' << image.persons << ',' << fold(g) << ','
        << g.region.centre_px.x() << ',' << g.region.centre_px.y() << ',';
    for (std::size_t i = 0; i < g.persons.size(); ++i) out << (i ? ";" : "") << g.persons[i];
    out << ',' << g.dont_care << ',' << csv_cell(g.other) << ',';
    if (set.feature_row[k] >= 0) out << score[k];
    out << ',' << same_body[k] << '\n';
  }
  if (!out) throw InputError(file + ": writing the held-out scores failed");
}

using ImageFilter = std::function<bool(std::size_t image)>;

struct Thresholds {
  double day = 0, night = 0;
};

// The first of the sorted scores at which `holds` turns true (it must stay true above).
std::optional<double> first_holding(const std::vector<double>& sorted, const std::function<bool(double)>& holds) {
  std::size_t lo = 0, hi = sorted.size();
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (holds(sorted[mid]))
      hi = mid;
    else
      lo = mid + 1;
  }
  if (lo == sorted.size()) return std::nullopt;
  return sorted[lo];
}

int run(const TrainThermalOptions& o) {
  if (o.folds == 1) throw InputError("--folds: 0 (no held-out figures) or at least 2");
  if (o.folds == 0 && !o.scores_out.empty())
    throw InputError("--held-out-scores: needs folds (with --folds 0 nothing is scored held out)");
  ThermalEvalOptions options;
  options.hfov_deg = o.hfov_deg;
  options.features = true;
  if (!o.config_file.empty())
    detection::apply_parameters(detection::thermal_parameters(), read_json_file(o.config_file),
                                o.config_file + ":thermal", options.config);
  const LabelledRegions set = collect_regions(labelled_folders(o.images, o.annotations), options);
  if (set.features.empty()) throw InputError(o.images.front() + ": no region passed the filters; nothing to train on");

  std::map<std::string, int> fold_of;
  for (const auto& image : set.images) fold_of.emplace(flight_of(image.name), 0);
  int next = 0;
  for (auto& [flight, fold] : fold_of) fold = o.folds ? next++ % o.folds : 0;
  std::vector<int> image_fold(set.images.size(), 0);
  if (o.folds_of == FoldsOf::image) {
    // Dealt in file-name order, so a flight's neighbouring frames land in different folds: what
    // a held-out set of other frames from the same flights (the dataset's own test split) sees.
    std::vector<std::size_t> order(set.images.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return set.images[a].stem < set.images[b].stem; });
    for (std::size_t i = 0; i < order.size(); ++i) image_fold[order[i]] = o.folds ? static_cast<int>(i) % o.folds : 0;
  } else {
    for (std::size_t i = 0; i < set.images.size(); ++i) image_fold[i] = fold_of.at(flight_of(set.images[i].name));
  }
  auto fold = [&](const LabelledRegions::Region& g) { return image_fold[static_cast<std::size_t>(g.image)]; };

  // Per fold: the model, its held-out scores, and the thresholds that keep each share of its
  // training persons (the chosen share, and a sweep to show the trade-off).
  const std::vector<double> sweep = {0.9, 0.95, 0.97, 0.98, 0.99, 0.995};
  std::vector<double> score(set.regions.size(), 0.0);
  std::vector<std::vector<double>> thresholds(static_cast<std::size_t>(o.folds));
  std::vector<double> chosen(static_cast<std::size_t>(o.folds));
  // Each model trains on one thread (so alike on every machine): the folds and the final model
  // (job o.folds) are fitted side by side, each job writing only its own fold's entries.
  const Rows all = training_rows(set, [](const auto&) { return true; }, o.negative_share);
  std::optional<detection::RegionModel> final_model;
  auto fit = [&](int f) {
    if (f == o.folds) {
      final_model = detection::RegionModel::train(all.features, all.person, o.train);
      return;
    }
    const Rows rows = training_rows(set, [&](const auto& g) { return fold(g) != f; }, o.negative_share);
    const detection::RegionModel model = detection::RegionModel::train(rows.features, rows.person, o.train);
    chosen[static_cast<std::size_t>(f)] = model.threshold(false);  // trained: one threshold
    std::vector<double> persons;
    const std::vector<double> training_scores = model.scores(rows.features);
    for (std::size_t i = 0; i < training_scores.size(); ++i)
      if (rows.person[i]) persons.push_back(training_scores[i]);
    std::sort(persons.begin(), persons.end());
    for (const double keep : sweep)
      thresholds[static_cast<std::size_t>(f)].push_back(
          persons[std::min(persons.size() - 1, static_cast<std::size_t>((1.0 - keep) * static_cast<double>(persons.size())))]);
    std::vector<std::size_t> held;
    cv::Mat held_rows;
    for (std::size_t k = 0; k < set.regions.size(); ++k)
      if (set.feature_row[k] >= 0 && fold(set.regions[k]) == f) {
        held.push_back(k);
        held_rows.push_back(set.features.row(set.feature_row[k]));
      }
    const std::vector<double> held_scores = model.scores(held_rows);
    for (std::size_t i = 0; i < held.size(); ++i) score[held[i]] = held_scores[i];
  };
  std::atomic<int> next_job{0};
  std::vector<std::exception_ptr> failures(static_cast<std::size_t>(o.folds) + 1);
  auto worker = [&] {
    for (int f = next_job++; f <= o.folds; f = next_job++) try {
        fit(f);
      } catch (...) {
        failures[static_cast<std::size_t>(f)] = std::current_exception();
      }
  };
  const int threads = std::clamp(o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency()), 1,
                                 o.folds + 1);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (const auto& e : failures)
    if (e) std::rethrow_exception(e);
  const std::vector<bool> second =
      o.folds ? same_body_twice(set, score) : std::vector<bool>(set.regions.size(), false);
  auto night_of = [&](const LabelledRegions::Region& g) { return set.images[static_cast<std::size_t>(g.image)].name.night; };
  // The held-out figures over the images `include` holds (all when empty) when a region of fold f,
  // by day or night, is kept at threshold(f, night).
  auto held_out_at = [&](const std::function<double(int, bool)>& threshold, const ImageFilter& include = {}) {
    return report_regions(
        set,
        [&](std::size_t k) {
          const auto& g = set.regions[k];
          if (set.feature_row[k] < 0) return g.region.rejected;
          if (score[k] < threshold(fold(g), night_of(g))) return detection::RejectReason::not_person_like;
          return second[k] ? detection::RejectReason::same_body : detection::RejectReason::none;
        },
        include);
  };
  const ThermalEvalReport filters = report_regions(set, [&](std::size_t k) { return set.regions[k].region.rejected; });
  const ThermalEvalReport held_out =
      o.folds ? held_out_at([&](int f, bool) { return chosen[static_cast<std::size_t>(f)]; }) : ThermalEvalReport{};
  nlohmann::json trade_off = nlohmann::json::array();
  for (std::size_t i = 0; i < sweep.size() && o.folds > 0; ++i) {
    const ThermalEvalReport r = held_out_at([&](int f, bool) { return thresholds[static_cast<std::size_t>(f)][i]; });
    trade_off.push_back({{"keep_person_fraction", sweep[i]},
                         {"recall", r.all.recall()},
                         {"recall_day", r.day.recall()},
                         {"recall_night", r.night.recall()},
                         {"false_per_image", r.all.false_per_image()}});
  }
  // Thresholds over the folds' held-out scores. Deeper trees score training persons so far above
  // unseen ones that a share of the training persons says little about unseen flights (depth 4:
  // keeping 0.995 of them kept 0.67 of the held-out persons, at 0.9 false/img); the fold models'
  // scores on flights they did not see say what a threshold does there.
  auto held_scores = [&](const ImageFilter& include) {
    std::vector<double> held;
    for (std::size_t k = 0; k < set.regions.size(); ++k)
      if (set.feature_row[k] >= 0 && (!include || include(static_cast<std::size_t>(set.regions[k].image))))
        held.push_back(score[k]);
    std::sort(held.begin(), held.end());
    return held;
  };
  const std::vector<double> all_held = o.folds > 0 ? held_scores({}) : std::vector<double>{};
  // One threshold, the lowest keeping the held-out false candidates per image within a rate.
  nlohmann::json at_rate = nlohmann::json::array();
  for (const double rate : {3.0, 5.0, 10.0, 15.0}) {
    const auto t = first_holding(all_held, [&](double t) {
      return held_out_at([&](int, bool) { return t; }).all.false_per_image() <= rate;
    });
    if (!t) continue;
    const ThermalEvalReport r = held_out_at([&](int, bool) { return *t; });
    at_rate.push_back({{"false_per_image_at_most", rate},
                       {"recall", r.all.recall()},
                       {"recall_day", r.day.recall()},
                       {"recall_night", r.night.recall()},
                       {"false_per_image", r.all.false_per_image()}});
  }
  // The written model's two thresholds, day and night, set on the held-out scores of the images
  // `include` holds. On held-out flights one threshold reached 0.92 of the night persons only at
  // 11.7 false/img, while by night a person stands out on cool ground and a lower threshold there
  // buys more persons per false alarm than by day (docs/detection-config.md). So from the lowest
  // threshold within the rate, the night one is lowered until it keeps --night-recall of the night
  // persons, and the day one raised to stay within the rate. When the rate cannot pay for that
  // share (or the filters never reach it), one threshold serves both.
  auto choose_thresholds = [&](const ImageFilter& include) -> std::optional<Thresholds> {
    const std::vector<double> held = held_scores(include);
    auto at = [&](double day, double night) {
      return held_out_at([&](int, bool is_night) { return is_night ? night : day; }, include);
    };
    const auto one = first_holding(held, [&](double t) { return at(t, t).all.false_per_image() <= o.held_out_false_rate; });
    if (!one) return std::nullopt;
    constexpr double kNothing = std::numeric_limits<double>::infinity();  // day: irrelevant to night recall
    if (o.night_recall > 0 && at(kNothing, *one).night.recall() < o.night_recall) {
      // Night recall falls as its threshold rises: the highest threshold keeping the share is the
      // one before the first that loses it (none when even the lowest loses it, or no night persons).
      const auto losing = first_holding(held, [&](double t) { return at(kNothing, t).night.recall() < o.night_recall; });
      const auto below = std::lower_bound(held.begin(), held.end(), losing.value_or(held.front()));
      if (below != held.begin()) {
        const double night = *(below - 1);
        const auto day =
            first_holding(held, [&](double t) { return at(t, night).all.false_per_image() <= o.held_out_false_rate; });
        if (day) return Thresholds{*day, night};
      }
    }
    return Thresholds{*one, *one};
  };
  std::optional<Thresholds> shipped;
  ThermalEvalReport held_out_shipped, held_out_nested;
  std::vector<Thresholds> nested;  // per fold: set on the other folds' held-out scores
  if (o.folds > 0 && o.held_out_false_rate > 0) {
    shipped = choose_thresholds({});
    if (!shipped)
      throw InputError("--held-out-false-rate " + geo::format_number(o.held_out_false_rate) +
                       ": no threshold gets the held-out false candidates that low");
    held_out_shipped = held_out_at([&](int, bool night) { return night ? shipped->night : shipped->day; });
    final_model->set_thresholds(shipped->day, shipped->night);
    // The shipped figures are set on the images they are judged on, by two numbers. Set on the
    // other folds and judged on each fold, they are what an unseen set would see.
    for (int f = 0; f < o.folds; ++f) {
      const auto t = choose_thresholds([&](std::size_t image) { return image_fold[image] != f; });
      if (!t) break;
      nested.push_back(*t);
    }
    if (static_cast<int>(nested.size()) == o.folds)
      held_out_nested = held_out_at([&](int f, bool night) {
        const Thresholds& t = nested[static_cast<std::size_t>(f)];
        return night ? t.night : t.day;
      });
    else
      nested.clear();
  }

  const detection::RegionModel& model = *final_model;
  model.save(o.out);
  if (!o.scores_out.empty()) write_scores(o.scores_out, set, score, second, fold);

  nlohmann::json j;
  j["model"] = o.out;
  j["threshold"] = model.threshold(false);
  j["threshold_night"] = model.threshold(true);
  j["night_recall"] = o.night_recall;
  if (shipped) j["night_recall_met"] = held_out_shipped.night.recall() >= o.night_recall;
  j["trees"] = o.train.trees;
  j["depth"] = o.train.max_depth;
  j["learning_rate"] = o.train.learning_rate;
  j["training_regions"] = all.features.rows;
  j["negative_share"] = o.negative_share;
  j["training_persons"] = std::count(all.person.begin(), all.person.end(), 1);
  j["folds"] = o.folds;
  j["flights"] = fold_of.size();
  j["folds_of"] = o.folds_of == FoldsOf::image ? "image" : "flight";
  j["filters_only"] = filters.to_json();
  j["threshold_from"] = !shipped                         ? "keep"
                        : shipped->night != shipped->day ? "held_out_false_rate_and_night_recall"
                                                         : "held_out_false_rate";
  const ThermalEvalReport& reported = shipped ? held_out_shipped : held_out;
  if (o.folds > 0) j["held_out"] = reported.to_json();
  j["held_out_trade_off"] = trade_off;
  j["held_out_at_false_rate"] = at_rate;
  if (!nested.empty()) {
    j["held_out_nested"] = held_out_nested.to_json();
    for (const Thresholds& t : nested) j["held_out_nested"]["thresholds"].push_back({{"day", t.day}, {"night", t.night}});
  }
  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << std::fixed << std::setprecision(3) << "filters only:        recall " << filters.all.recall() << " (day "
            << filters.day.recall() << ", night " << filters.night.recall() << "), " << std::setprecision(1)
            << filters.all.false_per_image() << " false/img\n";
  if (filters.images_without_annotation || filters.annotations_without_image)
    std::cout << "left out: " << filters.images_without_annotation << " images without an annotation, "
              << filters.annotations_without_image << " annotations without an image\n";
  if (o.folds > 0)
    std::cout << std::setprecision(3) << "with model, held out: recall " << reported.all.recall() << " (day "
              << reported.day.recall() << ", night " << reported.night.recall() << "), " << std::setprecision(1)
              << reported.all.false_per_image() << " false/img (" << o.folds
              << (o.folds_of == FoldsOf::image ? " folds of images; threshold " : " folds of whole flights; threshold ")
              << (!shipped                         ? "keeping --keep of the training persons"
                  : shipped->night != shipped->day ? "set for the held-out false/img, by night for --night-recall"
                                                   : "set for the held-out false/img")
              << ")\n";
  if (!nested.empty())
    std::cout << std::setprecision(3) << "  thresholds set on the other folds: recall " << held_out_nested.all.recall()
              << " (day " << held_out_nested.day.recall() << ", night " << held_out_nested.night.recall() << "), "
              << std::setprecision(1) << held_out_nested.all.false_per_image() << " false/img\n";
  if (o.folds > 0) std::cout << "held out, threshold keeping a share of the training persons:\n";
  for (const auto& t : trade_off)
    std::cout << "  keep " << std::setprecision(3) << t["keep_person_fraction"].get<double>() << ": recall "
              << t["recall"].get<double>() << " (day " << t["recall_day"].get<double>() << ", night "
              << t["recall_night"].get<double>() << "), " << std::setprecision(1) << t["false_per_image"].get<double>()
              << " false/img\n";
  if (!at_rate.empty()) std::cout << "held out, one threshold over all folds' scores set for a false/img rate:\n";
  for (const auto& t : at_rate)
    std::cout << "  <= " << std::setprecision(0) << t["false_per_image_at_most"].get<double>() << " false/img: recall "
              << std::setprecision(3) << t["recall"].get<double>() << " (day " << t["recall_day"].get<double>()
              << ", night " << t["recall_night"].get<double>() << "), " << std::setprecision(1)
              << t["false_per_image"].get<double>() << " false/img\n";
  std::cout << "model written to " << o.out << " (trained on all " << all.features.rows << " regions; threshold day "
            << std::setprecision(3) << model.threshold(false) << ", night " << model.threshold(true) << ")\n";
  return 0;
}

}  // namespace

void add_train_commands(CLI::App& app, Action& action) {
  CLI::App* train = app.add_subcommand("train", "Fit a learned stage on labelled data");
  train->require_subcommand(1);
  auto o = std::make_shared<TrainThermalOptions>();
  CLI::App* thermal = train->add_subcommand("thermal", "The thermal region model on labelled drone thermal images (HIT-UAV)");
  add_labelled_folder_options(*thermal, o->images, o->annotations);
  thermal->add_option("--out", o->out, "model file to write (XGBoost's own model file, .ubj)")->required();
  thermal->add_option("--hfov-deg", o->hfov_deg, "horizontal field of view of the thermal camera, degrees");
  thermal->add_option("--config", o->config_file, "JSON object of thermal keys: the candidate filters the model follows");
  thermal->add_option("--folds", o->folds, "cross-validation folds (of what: --folds-of; 0 = none)")
      ->check(CLI::Range(0, 50));
  thermal->add_option("--folds-of", o->folds_of,
                      "what a fold holds: whole flights (no near-twin frame of a test image is trained on) or "
                      "images dealt in name order (other frames of the flights trained on, like a random split)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, FoldsOf>{{"flight", FoldsOf::flight},
                                                                        {"image", FoldsOf::image}}));
  thermal->add_option("--trees", o->train.trees, "boosting rounds, one tree each")->check(CLI::Range(1, 5000));
  thermal->add_option("--depth", o->train.max_depth, "depth of each tree")->check(CLI::Range(1, 10));
  thermal->add_option("--learning-rate", o->train.learning_rate, "each tree's share (XGBoost's eta)")
      ->check(CLI::Range(0.001, 1.0));
  thermal->add_option("--keep", o->train.keep_person_fraction, "share of training persons the threshold keeps")
      ->check(CLI::Range(0.5, 1.0));
  thermal->add_option("--held-out-false-rate", o->held_out_false_rate,
                      "with --folds: the written model's threshold gives this many false candidates per image on the "
                      "held-out scores (0: the threshold keeps --keep of the training persons)")
      ->check(CLI::Range(0.0, 1000.0));
  thermal->add_option("--night-recall", o->night_recall,
                      "with --held-out-false-rate: when one threshold keeps less than this share of the held-out "
                      "night persons, the night threshold is lowered until it keeps it and the day threshold raised "
                      "to stay within the rate; if the rate cannot pay for it, one threshold (0: always one)")
      ->check(CLI::Range(0.0, 1.0));
  thermal->add_option("--negative-share", o->negative_share,
                      "share of the non-person regions trained on (every k-th; held-out figures use all)")
      ->check(CLI::Range(0.01, 1.0));
  thermal->add_option("--threads", o->threads, "models fitted side by side (0: one per core)")->check(CLI::Range(0, 64));
  thermal->add_option("--held-out-scores", o->scores_out,
                      "with --folds: CSV to write every region's held-out score to (for studying thresholds)");
  thermal->add_flag("--json", o->json, "print JSON");
  thermal->callback([&action, o] { action = [o] { return run(*o); }; });
}

}  // namespace sar::tools
