// `sar eval thermal`: the thermal stage against labelled real thermal imagery.
#include <sar/geo/error.hpp>
#include <sar/tools/thermal_eval.hpp>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <iostream>
#include <fstream>
#include <regex>
#include <sstream>

namespace sar::tools {

HitUavName parse_hit_uav_name(const std::string& stem) {
  static const std::regex re(R"(^([01])_(\d+)_(\d+)_\d+_\d+$)");
  std::smatch m;
  if (!std::regex_match(stem, m, re))
    throw InputError(stem + ": not a HIT-UAV name {0|1}_{altitude}_{angle}_{0}_{frame}");
  HitUavName n;
  n.night = m[1] == "1";
  n.altitude_m = std::stod(m[2]);
  n.camera_angle_deg = std::stod(m[3]);
  if (n.altitude_m <= 0 || n.camera_angle_deg <= 0 || n.camera_angle_deg > 90)
    throw InputError(stem + ": altitude or camera angle out of range");
  return n;
}

std::vector<VocBox> read_voc(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot read the annotation");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  static const std::regex object(R"(<object>([\s\S]*?)</object>)");
  static const std::regex name(R"(<name>\s*([^<]+?)\s*</name>)");
  auto field = [&](const std::string& body, const char* tag) {
    const std::regex re(std::string("<") + tag + R"(>\s*(-?[0-9.]+)\s*</)" + tag + ">");
    std::smatch m;
    if (!std::regex_search(body, m, re)) throw InputError(file.string() + ": object without <" + tag + ">");
    return static_cast<int>(std::lround(std::stod(m[1])));
  };
  std::vector<VocBox> boxes;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), object); it != std::sregex_iterator(); ++it) {
    const std::string body = (*it)[1];
    std::smatch m;
    if (!std::regex_search(body, m, name)) throw InputError(file.string() + ": object without <name>");
    boxes.push_back({m[1], field(body, "xmin"), field(body, "ymin"), field(body, "xmax"), field(body, "ymax")});
  }
  return boxes;
}

nlohmann::json ThermalEvalReport::to_json() const {
  nlohmann::json j;
  j["images"] = all.images;
  j["images_without_annotation"] = images_without_annotation;  // left out
  j["persons"] = all.persons;
  j["recall"] = all.recall();
  j["recall_day"] = day.recall();
  j["recall_night"] = night.recall();
  j["false_per_image"] = all.false_per_image();
  j["false_per_image_day"] = day.false_per_image();
  j["false_per_image_night"] = night.false_per_image();
  j["candidates_per_image"] = all.candidates_per_image();
  j["ms_per_image"] = ms_per_image;
  j["missed_because"] = missed_because;
  j["false_on"] = false_on;
  for (const auto& [angle, c] : by_angle_deg)
    j["by_camera_angle"][std::to_string(angle)] = {{"images", c.images},
                                                   {"persons", c.persons},
                                                   {"recall", c.recall()},
                                                   {"false_per_image", c.false_per_image()}};
  return j;
}

std::vector<LabelledFolder> labelled_folders(const std::vector<std::string>& images,
                                             const std::vector<std::string>& annotations) {
  if (images.size() != annotations.size())
    throw InputError("--images and --annotations: " + std::to_string(images.size()) + " folders of images but " +
                     std::to_string(annotations.size()) + " of annotations; give one of each, in the same order");
  std::vector<LabelledFolder> out;
  for (std::size_t i = 0; i < images.size(); ++i) out.push_back({images[i], annotations[i]});
  return out;
}

LabelledRegions collect_regions(const std::vector<LabelledFolder>& folders, const ThermalEvalOptions& options) {
  struct File {
    std::filesystem::path image, annotation;
  };
  std::vector<File> files;
  std::map<std::string, std::filesystem::path> folder_of_stem;
  int unlabelled = 0;
  for (const auto& folder : folders) {
    if (!std::filesystem::is_directory(folder.images))
      throw InputError(folder.images.string() + ": not a folder of images");
    if (!std::filesystem::is_directory(folder.annotations))
      throw InputError(folder.annotations.string() + ": not a folder of annotations");
    std::vector<std::filesystem::path> in_folder;
    for (const auto& e : std::filesystem::directory_iterator(folder.images)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if (ext == ".jpg" || ext == ".jpeg" || ext == ".png") in_folder.push_back(e.path());
    }
    std::sort(in_folder.begin(), in_folder.end());
    std::size_t labelled = 0;
    for (const auto& image : in_folder) {
      auto xml = folder.annotations / (image.stem().string() + ".xml");
      if (!std::filesystem::exists(xml)) {
        ++unlabelled;
        continue;
      }
      ++labelled;
      const auto [seen, fresh] = folder_of_stem.emplace(image.stem().string(), folder.images);
      if (!fresh)
        throw InputError(image.string() + ": " + image.stem().string() + " is also in " + seen->second.string() +
                         "; each image once");
      files.push_back({image, std::move(xml)});
    }
    // A pair that matches nothing would report recall 0 of nobody, or drop out of the set unseen.
    if (labelled == 0)
      throw InputError(folder.images.string() + ": none of its " + std::to_string(in_folder.size()) +
                       " images (.jpg, .jpeg, .png) has an annotation (same name, .xml) in " + folder.annotations.string());
  }

  // Each image by its own light: the file name says day or night, whatever the config's `night`.
  auto detector_for = [&](bool night) {
    detection::ThermalConfig config = options.config;
    config.night = night;
    detection::ThermalDetector d(config, detection::ThermalEncoding::gray8);
    d.set_frame_statistics(options.features);  // the model's features need them
    d.set_region_model(options.model);
    return d;
  };
  const detection::ThermalDetector day = detector_for(false), night = detector_for(true);
  LabelledRegions set;
  set.unlabelled_images = unlabelled;
  std::vector<cv::Mat> rows;
  for (const auto& [file, xml] : files) {
    const HitUavName name = parse_hit_uav_name(file.stem().string());
    const cv::Mat image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (image.empty()) throw InputError(file.string() + ": cannot decode the image");
    const geo::Camera camera(geo::CameraIntrinsics::from_hfov(image.cols, image.rows, geo::deg_to_rad(options.hfov_deg)));
    detection::View view;
    view.camera = &camera;
    geo::VehiclePose vehicle;
    vehicle.position_ned_m = {0, 0, -name.altitude_m};
    view.pose = geo::camera_pose(vehicle, {0, geo::deg_to_rad(-name.camera_angle_deg)}, {});

    const auto t0 = std::chrono::steady_clock::now();
    const detection::ThermalResult found = (name.night ? night : day).detect(image, view);
    set.detect_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    const std::vector<VocBox> boxes = read_voc(xml);
    auto inside = [&](const VocBox& b, const Eigen::Vector2d& p) {
      return p.x() >= b.xmin - options.margin_px && p.x() <= b.xmax + options.margin_px &&
             p.y() >= b.ymin - options.margin_px && p.y() <= b.ymax + options.margin_px;
    };
    LabelledRegions::Image record{file.stem().string(), name, 0};
    std::vector<const VocBox*> persons;
    for (const auto& b : boxes)
      if (b.name == "Person") persons.push_back(&b);
    record.persons = static_cast<int>(persons.size());
    const int index = static_cast<int>(set.images.size());
    set.images.push_back(record);
    for (const detection::ThermalRegion& r : found.regions) {
      LabelledRegions::Region out{index, r, {}, false, "background"};
      for (std::size_t k = 0; k < persons.size(); ++k)
        if (inside(*persons[k], r.centre_px)) out.persons.push_back(static_cast<int>(k));
      for (const auto& b : boxes) {
        if (b.name == "Person" || !inside(b, r.centre_px)) continue;
        out.dont_care |= b.name == "DontCare";
        out.other = b.name;
      }
      // Features of what passed the filters (a model's verdict or not): what a model sees.
      const bool filtered_in = r.rejected == detection::RejectReason::none || r.model_scored;
      set.feature_row.push_back(options.features && filtered_in ? static_cast<int>(rows.size()) : -1);
      if (options.features && filtered_in) rows.push_back(detection::region_features(image, r, view, found));
      set.regions.push_back(std::move(out));
    }
  }
  if (!rows.empty()) cv::vconcat(rows, set.features);
  return set;
}

ThermalEvalReport report_regions(const LabelledRegions& set,
                                 const std::function<detection::RejectReason(std::size_t)>& verdict,
                                 const std::function<bool(std::size_t image)>& include) {
  ThermalEvalReport report;
  std::vector<EvalCounts> per_image(set.images.size());
  std::vector<std::vector<std::string>> why(set.images.size());
  std::vector<std::vector<bool>> found(set.images.size());
  for (std::size_t i = 0; i < set.images.size(); ++i) {
    per_image[i].images = 1;
    per_image[i].persons = set.images[i].persons;
    why[i].assign(static_cast<std::size_t>(set.images[i].persons), "no_region");
    found[i].assign(static_cast<std::size_t>(set.images[i].persons), false);
  }
  for (std::size_t k = 0; k < set.regions.size(); ++k) {
    const auto& g = set.regions[k];
    const auto image = static_cast<std::size_t>(g.image);
    if (include && !include(image)) continue;
    const detection::RejectReason v = verdict(k);
    for (const int p : g.persons) {
      if (v == detection::RejectReason::none) found[image][static_cast<std::size_t>(p)] = true;
      else why[image][static_cast<std::size_t>(p)] = detection::to_string(v);
    }
    if (v != detection::RejectReason::none) continue;
    ++per_image[image].candidates;
    if (g.persons.empty()) ++report.false_on[g.dont_care ? "DontCare" : g.other];
    if (g.persons.empty() && !g.dont_care) ++per_image[image].false_candidates;  // DontCare is neither
  }
  for (std::size_t i = 0; i < set.images.size(); ++i) {
    if (include && !include(i)) continue;
    for (std::size_t p = 0; p < found[i].size(); ++p) {
      per_image[i].found += found[i][p];
      if (!found[i][p]) ++report.missed_because[why[i][p]];
    }
    const HitUavName& name = set.images[i].name;
    for (EvalCounts* group : {&report.all, name.night ? &report.night : &report.day,
                              &report.by_angle_deg[static_cast<int>(name.camera_angle_deg)]}) {
      group->images += per_image[i].images;
      group->persons += per_image[i].persons;
      group->found += per_image[i].found;
      group->candidates += per_image[i].candidates;
      group->false_candidates += per_image[i].false_candidates;
    }
  }
  report.images_without_annotation = set.unlabelled_images;
  report.ms_per_image = set.images.empty() ? 0.0 : set.detect_ms / static_cast<double>(set.images.size());
  return report;
}

ThermalEvalReport evaluate_thermal(const std::vector<LabelledFolder>& folders, const ThermalEvalOptions& options) {
  const LabelledRegions set = collect_regions(folders, options);
  return report_regions(set, [&](std::size_t k) { return set.regions[k].region.rejected; });
}

}  // namespace sar::tools
