// Real human appearance for the simulator, tests and benchmarks: walkers cut out of OpenCV's
// vtest.avi (Debian opencv-doc; a static camera, so a median background gives each walker a mask).
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

namespace sar::sim {

/// vtest.avi from opencv-doc, or the project's unpacked cache (scripts/setup), or $SAR_VTEST_AVI.
[[nodiscard]] std::optional<std::filesystem::path> vtest_avi();

struct PedestrianCrop {
  cv::Mat bgr;   ///< the walker's bounding box with a margin
  cv::Mat mask;  ///< 255 on the walker
  int frame = 0;
};

/// Walkers at least `min_height_px` tall from frames [first, first + count). Throws
/// sar::InputError naming the file when it cannot be decoded.
/// `accept`, when given, is asked about every walker that passes the shape checks (the crop upright
/// at the video's resolution) and can turn it down. It is called on a thread of its own (one, in
/// the order the walkers were found) while decoding goes on; what it throws is rethrown here.
[[nodiscard]] std::vector<PedestrianCrop> pedestrian_crops(
    const std::filesystem::path& video, int first, int count, int min_height_px = 70,
    const std::function<bool(const cv::Mat& crop_bgr)>& accept = {});

/// Accepts a walker when OpenCV's full-body cascade (`cascade_xml`) finds it upright both at the
/// video's resolution and scaled to `height_px` tall. Some vtest walkers are never recognised,
/// even upright and sharp (light clothes on light pavement, the sign post in front): bodies drawn
/// from them would measure the cascade's training, not the search system.
[[nodiscard]] std::function<bool(const cv::Mat&)> cascade_recognises(const std::filesystem::path& cascade_xml,
                                                                    int height_px = 48);

/// The simulator's bodies: every walker of the whole clip that the full-body cascade in
/// `cascade_dir` recognises (see cascade_recognises), one per walker and second.
[[nodiscard]] std::vector<PedestrianCrop> recognisable_walkers(const std::filesystem::path& video,
                                                               const std::filesystem::path& cascade_dir);

}  // namespace sar::sim
