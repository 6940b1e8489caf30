// Evaluation of the thermal stage on real drone thermal images with Pascal VOC person boxes
// (HIT-UAV: altitude and camera angle in the file names, the field of view as a parameter).
#pragma once

#include <sar/detection/region_model.hpp>
#include <sar/detection/thermal.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <map>
#include <string>
#include <vector>

namespace sar::tools {

/// What a HIT-UAV file name says: {0=day,1=night}_{altitude m}_{camera angle deg, 90 = nadir}_0_{frame}.
struct HitUavName {
  bool night = false;
  double altitude_m = 0;
  double camera_angle_deg = 90;  ///< depression of the optical axis below the horizon
};
/// Throws sar::InputError naming the file when the name does not follow the pattern.
[[nodiscard]] HitUavName parse_hit_uav_name(const std::string& stem);

/// An annotated box, pixel coordinates inclusive.
struct VocBox {
  std::string name;
  int xmin = 0, ymin = 0, xmax = 0, ymax = 0;
};
/// Reads the objects of a Pascal VOC annotation of a width_px x height_px image (sar::InputError
/// naming the file and the object when it is not well-formed XML, not VOC, drawn on another size,
/// or a box is not a box inside the image).
[[nodiscard]] std::vector<VocBox> read_voc(const std::filesystem::path& file, int width_px, int height_px);
/// A labelled thermal image as 8-bit grey (sar::InputError naming it when it cannot be decoded,
/// is cut short, is not 8-bit, or is too small or too big to be a frame).
[[nodiscard]] cv::Mat read_thermal_image(const std::filesystem::path& file);

/// Recall and false candidates over a group of images.
struct EvalCounts {
  int images = 0, persons = 0, found = 0, candidates = 0, false_candidates = 0;
  [[nodiscard]] double recall() const { return persons ? double(found) / persons : 0.0; }
  [[nodiscard]] double false_per_image() const { return images ? double(false_candidates) / images : 0.0; }
  [[nodiscard]] double candidates_per_image() const { return images ? double(candidates) / images : 0.0; }
};

struct ThermalEvalReport {
  EvalCounts all, day, night;
  std::map<int, EvalCounts> by_angle_deg;
  double ms_per_image = 0;
  int images_without_annotation = 0;  ///< found in the folders but left out: nothing to judge them by
  int annotations_without_image = 0;  ///< the same, the other way round: persons nobody can look for
  std::map<std::string, int> missed_because;  ///< missed persons by the reject reason of a region on them
  std::map<std::string, int> false_on;  ///< candidates on no Person box, by the class of box they fell in
  [[nodiscard]] nlohmann::json to_json() const;
};

struct ThermalEvalOptions {
  double hfov_deg = 32.0;  ///< thermal camera horizontal field of view
  double margin_px = 2.0;  ///< a candidate centre within this of a Person box finds it
  detection::ThermalConfig config;
  std::shared_ptr<const detection::RegionModel> model;  ///< optional learned person check
  bool features = false;  ///< compute region_features for the regions that pass the filters
};

/// Every region the thermal stage found on a labelled image set, with what it fell on: the input
/// of both the evaluation and the training of a region model.
struct LabelledRegions {
  struct Image {
    std::string stem;
    HitUavName name;
    int persons = 0;
  };
  struct Region {
    int image = 0;
    detection::ThermalRegion region;
    std::vector<int> persons;  ///< indices (within its image) of the Person boxes it lies in
    bool dont_care = false;    ///< lies in a DontCare box (neither right nor wrong)
    std::string other = "background";  ///< class of a non-Person box it lies in
  };
  std::vector<Image> images;
  std::vector<Region> regions;
  cv::Mat features;  ///< with options.features: one row per region that passed the filters, else empty
  std::vector<int> feature_row;  ///< per region: its row in features, or -1
  double detect_ms = 0;  ///< thermal stage time over all images
  int unlabelled_images = 0;  ///< images without an annotation, left out
  int orphan_annotations = 0;  ///< annotations without an image (.jpg, .jpeg, .png of their stem)
};

/// A folder of images and the folder of their annotations (same stems, .xml).
struct LabelledFolder {
  std::filesystem::path images, annotations;
};
/// Pairs --images and --annotations given in the same order (sar::InputError when the counts differ).
[[nodiscard]] std::vector<LabelledFolder> labelled_folders(const std::vector<std::string>& images,
                                                           const std::vector<std::string>& annotations);

/// Runs the thermal stage over every image with an annotation, folder by folder in the order
/// given, each in name order. An image stem in two folders is refused: the folds of flights and
/// of images would count it twice.
[[nodiscard]] LabelledRegions collect_regions(const std::vector<LabelledFolder>& folders,
                                              const ThermalEvalOptions& options);

/// Recall and false candidates when the regions for which `verdict` returns RejectReason::none are
/// the candidates; the others' verdicts explain the misses. Over the images `include` holds (by
/// index in set.images; all when empty).
[[nodiscard]] ThermalEvalReport report_regions(
    const LabelledRegions& set, const std::function<detection::RejectReason(std::size_t)>& verdict,
    const std::function<bool(std::size_t image)>& include = {});

/// collect_regions + report_regions with the detector's own verdicts.
[[nodiscard]] ThermalEvalReport evaluate_thermal(const std::vector<LabelledFolder>& folders,
                                                 const ThermalEvalOptions& options);

}  // namespace sar::tools
