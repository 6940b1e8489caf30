// `sar eval thermal`.
#include <sar/tools/commands.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/tools/mission_eval.hpp>
#include <sar/tools/thermal_eval.hpp>

#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>

namespace sar::tools {
namespace {

struct EvalThermalOptions {
  std::vector<std::string> images, annotations;
  std::string config_file, model_file;
  double hfov_deg = 32.0;
  bool json = false, filters_only = false;
};

// The project's detector for 8-bit drone thermal footage, trained on HIT-UAV (data/models/README
// in docs/detection-config.md): what `sar eval thermal` measures unless told otherwise.
const std::filesystem::path kShippedModels = std::filesystem::path(SAR_SOURCE_DIR) / "data" / "models";
const std::filesystem::path kShippedConfig = kShippedModels / "hit-uav-thermal.json";
const std::filesystem::path kShippedModel = kShippedModels / "hit-uav-person.ubj";

void print_row(const char* label, const EvalCounts& c) {
  std::cout << std::left << std::setw(10) << label << std::right << std::setw(7) << c.images << std::setw(9)
            << c.persons << std::fixed << std::setprecision(3) << std::setw(9) << c.recall() << std::setprecision(2)
            << std::setw(12) << c.false_per_image() << std::setw(12) << c.candidates_per_image() << "\n";
}

int run(const EvalThermalOptions& o) {
  ThermalEvalOptions options;
  options.hfov_deg = o.hfov_deg;
  // Nothing chosen: the shipped filters and model. --config alone: those filters, no model.
  const bool shipped = !o.filters_only && o.config_file.empty() && o.model_file.empty();
  const std::string config_file = shipped ? kShippedConfig.string() : o.config_file;
  const std::string model_file = shipped ? kShippedModel.string() : o.model_file;
  if (!config_file.empty()) {
    const nlohmann::json j = read_json_file(config_file);
    detection::apply_parameters(detection::thermal_parameters(), j, config_file + ":thermal", options.config);
  }
  if (!model_file.empty())
    options.model = std::make_shared<const detection::RegionModel>(detection::RegionModel::load(model_file));
  const ThermalEvalReport r = evaluate_thermal(labelled_folders(o.images, o.annotations), options);
  if (o.json) {
    nlohmann::json j = r.to_json();
    j["config"] = config_file.empty() ? nlohmann::json("defaults") : nlohmann::json(config_file);
    j["model"] = model_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(model_file);
    if (options.model)  // each image at its own light's threshold (its file name says which)
      j["model_threshold"] = {{"day", options.model->threshold(false)}, {"night", options.model->threshold(true)}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << "filters: " << (config_file.empty() ? "defaults" : config_file)
            << "; region model: " << (model_file.empty() ? "none" : model_file);
  if (options.model)
    std::cout << " (threshold day " << std::setprecision(3) << options.model->threshold(false) << ", night "
              << options.model->threshold(true) << ")";
  std::cout << "\n";
  std::cout << "group      images  persons   recall  false/img  cand./img\n";
  print_row("all", r.all);
  print_row("day", r.day);
  print_row("night", r.night);
  for (const auto& [angle, c] : r.by_angle_deg) print_row(("angle " + std::to_string(angle)).c_str(), c);
  std::cout << std::setprecision(2) << r.ms_per_image << " ms per image\n";
  if (r.images_without_annotation)
    std::cout << r.images_without_annotation << " images without an annotation left out\n";
  if (r.annotations_without_image)
    std::cout << r.annotations_without_image << " annotations without an image left out\n";
  return 0;
}

}  // namespace

nlohmann::json read_json_file(const std::string& file) {
  return geo::parse_json(geo::read_text_file(file), file);
}

void add_labelled_folder_options(CLI::App& command, std::vector<std::string>& images,
                                 std::vector<std::string>& annotations) {
  command.add_option("--images", images, "folder of 8-bit thermal images (repeat for more, in pairs)")
      ->required()
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  command.add_option("--annotations", annotations, "folder of their Pascal VOC annotations (one per --images)")
      ->required()
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

void add_eval_commands(CLI::App& app, Action& action) {
  CLI::App* eval = app.add_subcommand("eval", "Measure a stage against ground truth");
  eval->require_subcommand(1);
  auto o = std::make_shared<EvalThermalOptions>();
  CLI::App* thermal = eval->add_subcommand("thermal", "Thermal candidates on labelled drone thermal images (HIT-UAV)");
  add_labelled_folder_options(*thermal, o->images, o->annotations);
  thermal->add_option("--hfov-deg", o->hfov_deg, "horizontal field of view of the thermal camera, degrees");
  auto* config = thermal->add_option("--config", o->config_file,
                                     "JSON object of thermal keys (docs/detection-config.md); alone: no region model");
  auto* model = thermal->add_option(
      "--model", o->model_file, "region model from `sar train thermal` (with the --config it was trained on)");
  thermal->add_flag("--filters-only", o->filters_only, "the default filters and no region model")
      ->excludes(config)
      ->excludes(model);
  thermal->add_flag("--json", o->json, "print JSON");
  thermal->callback([&action, o] { action = [o] { return run(*o); }; });
  add_eval_mission_command(*eval, action);
}

}  // namespace sar::tools
