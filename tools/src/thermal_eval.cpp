// `sar eval thermal`: the thermal stage against labelled real thermal imagery.
#include <sar/geo/error.hpp>
#include <sar/geo/jpeg.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/tools/thermal_eval.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <pugixml.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <regex>
#include <set>

namespace sar::tools {

HitUavName parse_hit_uav_name(const std::string& stem) {
  static const std::regex re(R"(^([01])_(\d+)_(\d+)_\d+_\d+$)");
  std::smatch m;
  if (!std::regex_match(stem, m, re))
    throw InputError(stem + ": not a HIT-UAV name {0|1}_{altitude}_{angle}_{0}_{frame}");
  HitUavName n;
  n.night = m[1] == "1";
  auto number = [](const std::string& digits) {
    double v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    return ec == std::errc() && end == digits.data() + digits.size() ? v : -1.0;  // -1: out of range below
  };
  n.altitude_m = number(m[2]);
  n.camera_angle_deg = number(m[3]);
  if (n.altitude_m <= 0 || n.altitude_m > 10000 || n.camera_angle_deg <= 0 || n.camera_angle_deg > 90)
    throw InputError(stem + ": altitude or camera angle out of range");
  return n;
}

namespace {

// An annotation is a few kilobytes; a file this big is not one (and would take minutes to match).
constexpr std::uintmax_t kMaxAnnotationBytes = 16u << 20;
// HIT-UAV's busiest frame holds 39 objects; fifty times that is not a frame's annotation (16 000
// objects took seconds an image to match against its regions).
constexpr int kMaxAnnotationObjects = 2000;
// The images are thermal frames: smaller than this cannot hold a person, larger is not a frame.
constexpr int kMinImageSidePx = 32, kMaxImageSidePx = 8192;
constexpr std::uintmax_t kMaxImageBytes = 256u << 20;

std::string trimmed(const char* text) {
  std::string_view v(text);
  const auto first = v.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  return std::string(v.substr(first, v.find_last_not_of(" \t\r\n") - first + 1));
}

// A box coordinate: a finite decimal number, as VOC writes them (some tools write 12.0).
double coordinate(const pugi::xml_node& box, const char* tag, const std::string& where) {
  const std::string text = trimmed(box.child_value(tag));
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    throw InputError(where + ": <" + tag + "> is '" + text.substr(0, 40) + "', not a number");
  return v;
}

}  // namespace

std::vector<VocBox> read_voc(const std::filesystem::path& file, int width_px, int height_px) {
  const std::string source = file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw InputError(source + ": cannot read the annotation (not a file)");
  const std::uintmax_t bytes = std::filesystem::file_size(file, ec);
  if (ec) throw InputError(source + ": cannot read the annotation (" + ec.message() + ")");
  if (bytes > kMaxAnnotationBytes)
    throw InputError(source + ": " + std::to_string(bytes) + " bytes; an annotation is at most " +
                     std::to_string(kMaxAnnotationBytes) + " bytes");
  pugi::xml_document doc;
  // Default parsing: no DTD entities are expanded and nothing is fetched, so no XML bomb.
  const pugi::xml_parse_result parsed =
      doc.load_file(file.c_str(), pugi::parse_default | pugi::parse_doctype);
  if (!parsed)
    throw InputError(source + ": byte " + std::to_string(parsed.offset) + ": not well-formed XML (" +
                     parsed.description() + ")");
  int roots = 0;
  for (const pugi::xml_node n : doc.children()) {
    // An entity the DTD defines would stay unexpanded in a class name: a person silently dropped.
    if (n.type() == pugi::node_doctype)
      throw InputError(source + ": has a DOCTYPE; Pascal VOC annotations have none");
    roots += n.type() == pugi::node_element;
  }
  const pugi::xml_node root = doc.document_element();
  if (roots != 1 || std::string_view(root.name()) != "annotation")
    throw InputError(source + ": not a Pascal VOC annotation (one <annotation> element, not " +
                     std::to_string(roots) + " top-level elements, the first <" + root.name() + ">)");
  // The size it was drawn on, when it says, is the image's: else the boxes are another image's.
  if (const pugi::xml_node size = root.child("size")) {
    const std::string w = trimmed(size.child_value("width")), h = trimmed(size.child_value("height"));
    if (w != std::to_string(width_px) || h != std::to_string(height_px))
      throw InputError(source + ": drawn on a " + w.substr(0, 20) + " x " + h.substr(0, 20) +
                       " image; the image is " + std::to_string(width_px) + " x " +
                       std::to_string(height_px));
  }
  std::vector<VocBox> boxes;
  int index = 0;
  for (const pugi::xml_node object : root.children("object")) {
    if (index == kMaxAnnotationObjects)
      throw InputError(source + ": more than " + std::to_string(kMaxAnnotationObjects) +
                       " objects; an annotation of one frame holds tens");
    const std::string where = source + ": object " + std::to_string(index++);
    const std::string name = trimmed(object.child_value("name"));
    if (name.empty()) throw InputError(where + ": no <name>");
    try {
      (void)nlohmann::json(name).dump();  // reports go out as JSON: the name must be UTF-8 text
    } catch (const nlohmann::json::exception&) {
      throw InputError(where + ": <name> is not UTF-8 text");
    }
    const pugi::xml_node box = object.child("bndbox");
    if (!box) throw InputError(where + " '" + name.substr(0, 40) + "': no <bndbox>");
    const double x0 = coordinate(box, "xmin", where), y0 = coordinate(box, "ymin", where),
                 x1 = coordinate(box, "xmax", where), y1 = coordinate(box, "ymax", where);
    // VOC's pixels count from 1, so a box may touch the far edge (xmax = width).
    if (!(x0 >= 0 && x0 < x1 && x1 <= width_px && y0 >= 0 && y0 < y1 && y1 <= height_px))
      throw InputError(where + " '" + name.substr(0, 40) + "': box (" + std::to_string(x0) + ", " +
                       std::to_string(y0) + ") - (" + std::to_string(x1) + ", " + std::to_string(y1) +
                       ") is empty, inverted or outside the " + std::to_string(width_px) + " x " +
                       std::to_string(height_px) + " image");
    boxes.push_back({name, static_cast<int>(std::lround(x0)), static_cast<int>(std::lround(y0)),
                     static_cast<int>(std::lround(x1)), static_cast<int>(std::lround(y1))});
  }
  return boxes;
}

// The image as 8-bit grey, or an error naming it: a 16-bit image cut to 8 bits, a truncated JPEG
// decoded half grey, or a frame too small or too big would be scored as if it were a frame.
cv::Mat read_thermal_image(const std::filesystem::path& file) {
  const std::string source = file.string();
  if (geo::named_jpeg(file)) {
    std::error_code ec;
    if (std::filesystem::file_size(file, ec) > kMaxImageBytes || ec)
      throw InputError(source + ": not a thermal frame (" + (ec ? ec.message() : "over 256 MiB") + ")");
    if (geo::jpeg_cut_short(file))
      throw InputError(source + ": a JPEG that does not end with its end-of-image marker (cut short?)");
  }
  cv::Mat image;
  try {
    image = cv::imread(source, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(source + ": cannot decode the image (" + e.err + ")");
  }
  if (image.empty()) throw InputError(source + ": cannot decode the image");
  if (image.depth() != CV_8U)
    throw InputError(source + ": not an 8-bit image (" + std::to_string(8 * image.elemSize1()) +
                     " bits per sample); convert it to 8-bit grey as the camera's own palette would");
  if (image.cols < kMinImageSidePx || image.rows < kMinImageSidePx || image.cols > kMaxImageSidePx ||
      image.rows > kMaxImageSidePx)
    throw InputError(source + ": " + std::to_string(image.cols) + " x " + std::to_string(image.rows) +
                     " pixels; a thermal frame here is " + std::to_string(kMinImageSidePx) + " to " +
                     std::to_string(kMaxImageSidePx) + " on a side");
  cv::Mat grey;
  if (image.channels() == 1)
    grey = image;
  else if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else
    throw InputError(source + ": " + std::to_string(image.channels()) +
                     " channels; a thermal frame has one or three");
  return grey;
}

nlohmann::json ThermalEvalReport::to_json() const {
  nlohmann::json j;
  j["images"] = all.images;
  j["images_without_annotation"] = images_without_annotation;  // left out
  j["annotations_without_image"] = annotations_without_image;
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
  if (!(options.hfov_deg >= 1 && options.hfov_deg <= 170))
    throw InputError("--hfov-deg " + geo::format_number(options.hfov_deg) +
                     ": a thermal camera's field of view is 1 to 170 degrees");
  struct File {
    std::filesystem::path image, annotation;
  };
  std::vector<File> files;
  std::map<std::string, std::filesystem::path> folder_of_stem;
  int unlabelled = 0, orphans = 0;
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
    std::set<std::string> image_stems;
    for (const auto& image : in_folder) image_stems.insert(image.stem().string());
    for (const auto& e : std::filesystem::directory_iterator(folder.annotations))
      if (e.path().extension() == ".xml" && !image_stems.count(e.path().stem().string())) ++orphans;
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
  set.orphan_annotations = orphans;
  std::vector<cv::Mat> rows;
  for (const auto& [file, xml] : files) {
    const HitUavName name = parse_hit_uav_name(file.stem().string());
    const cv::Mat image = read_thermal_image(file);
    const geo::Camera camera(geo::CameraIntrinsics::from_hfov(image.cols, image.rows, geo::deg_to_rad(options.hfov_deg)));
    detection::View view;
    view.camera = &camera;
    geo::VehiclePose vehicle;
    vehicle.position_ned_m = {0, 0, -name.altitude_m};
    view.pose = geo::camera_pose(vehicle, {0, geo::deg_to_rad(-name.camera_angle_deg)}, {});

    const auto t0 = std::chrono::steady_clock::now();
    const detection::ThermalResult found = (name.night ? night : day).detect(image, view);
    set.detect_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    const std::vector<VocBox> boxes = read_voc(xml, image.cols, image.rows);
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
    std::optional<detection::RegionFeatures> features_of;  // made only if a row is wanted
    for (const detection::ThermalRegion& r : found.regions) {
      // A core of a bigger warm region is a body only where a colour check says so: these
      // labelled frames are thermal only (the detector drops such a candidate without colour too).
      if (r.core_of_bigger) continue;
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
      if (options.features && filtered_in) {
        if (!features_of) features_of.emplace(image);
        rows.push_back(features_of->row(r, view, found));
      }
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
  report.annotations_without_image = set.orphan_annotations;
  report.ms_per_image = set.images.empty() ? 0.0 : set.detect_ms / static_cast<double>(set.images.size());
  return report;
}

ThermalEvalReport evaluate_thermal(const std::vector<LabelledFolder>& folders, const ThermalEvalOptions& options) {
  const LabelledRegions set = collect_regions(folders, options);
  return report_regions(set, [&](std::size_t k) { return set.regions[k].region.rejected; });
}

}  // namespace sar::tools
