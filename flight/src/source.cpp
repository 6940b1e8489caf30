// Frames of a flight, decoded and prepared for the detector.
#include <sar/flight/overlay.hpp>
#include <sar/flight/source.hpp>
#include <sar/flight/video.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/jpeg.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

namespace sar::flight {
namespace {

constexpr int kPaletteFrames = 12;
constexpr int kOverlayFrames = 16;

std::string size_text(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

// An image file, or empty with the reason's category ("missing image", "unreadable image"): no
// decoder's own warnings, and no exception for a header that promises more pixels than allowed.
cv::Mat read_image(const std::filesystem::path& file, int flags, std::string& why) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    why = "missing image";
    return {};
  }
  if (geo::jpeg_cut_short(file)) {
    why = "unreadable image (a JPEG cut short: no end-of-image marker; or over 256 MiB)";
    return {};
  }
  try {
    cv::Mat m = cv::imread(file.string(), flags);
    if (m.empty()) why = "unreadable image";
    return m;
  } catch (const cv::Exception& e) {
    why = "unreadable image (" + std::string(e.err) + ")";
    return {};
  }
}

}  // namespace

FrameSource::FrameSource(Flight flight) : flight_(std::move(flight)) {
  try {
    prepare();
  } catch (const InputError& e) {
    throw InputError(flight_.path.string() + ": " + e.what());
  }
}

long FrameSource::expected_frames() const {
  if (flight_.kind != "video") return static_cast<long>(flight_.frames.size());
  const double n = thermal_video_ ? thermal_video_->get(cv::CAP_PROP_FRAME_COUNT) : 0.0;
  return n > 0 ? static_cast<long>(n) : -1;
}

std::optional<cv::Mat> FrameSource::raw_thermal(const FrameRecord& r, std::string& why) const {
  cv::Mat m = read_image(r.thermal_file, cv::IMREAD_UNCHANGED, why);
  if (m.empty()) {
    why = why + ": " + r.source + ": the thermal image " + r.thermal_file.string();
    return std::nullopt;
  }
  return m;
}

// The frame as the detector takes it: 8-bit warmth (grey, or a palette's position) or 16-bit.
cv::Mat FrameSource::warmth(const cv::Mat& raw, std::string& why) const {
  cv::Mat out;
  switch (flight_.thermal.encoding) {
    case ThermalEncoding::gray16:
      if (raw.type() != CV_16UC1) why = "wrong image: thermal image is not 16-bit single-channel (the flight says gray16)";
      out = raw;
      break;
    case ThermalEncoding::gray8:
      if (raw.depth() != CV_8U) {
        why = "wrong image: thermal image is not 8-bit (the flight says gray8)";
      } else if (raw.channels() == 1) {
        out = raw;
      } else {
        std::vector<cv::Mat> ch;
        cv::split(raw, ch);
        // Grey stored as colour is grey; a colour image is a palette the flight did not declare.
        if (cv::norm(ch[0], ch[1], cv::NORM_INF) > 2 || cv::norm(ch[1], ch[2], cv::NORM_INF) > 2)
          why = "wrong image: thermal image is in colour (the flight says gray8; a palette is encoding palette)";
        cv::cvtColor(raw, out, raw.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
      }
      break;
    case ThermalEncoding::palette:
      if (raw.depth() != CV_8U || (raw.channels() != 3 && raw.channels() != 4)) {
        why = "wrong image: thermal image is not 8-bit colour (the flight says palette)";
      } else {
        cv::Mat bgr = raw;
        if (raw.channels() == 4) cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
        out = palette_->to_warmth(bgr);
      }
      break;
  }
  return out;
}

std::vector<cv::Mat> FrameSource::sample_thermal(int count) {
  std::vector<cv::Mat> out;
  if (flight_.kind == "video") {
    cv::VideoCapture cap = open_video(flight_.thermal_video);
    const double n = cap.get(cv::CAP_PROP_FRAME_COUNT);
    for (int k = 0; k < count && cap.isOpened(); ++k) {
      if (n > count) cap.set(cv::CAP_PROP_POS_FRAMES, std::floor(n * k / count));
      cv::Mat m;
      if (!cap.read(m) || m.empty()) break;
      out.push_back(m.clone());
    }
    return out;
  }
  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < flight_.frames.size(); ++i)
    if (flight_.frames[i].problem.empty()) usable.push_back(i);
  const std::size_t take = std::min<std::size_t>(usable.size(), static_cast<std::size_t>(count));
  for (std::size_t k = 0; k < take; ++k) {
    std::string why;
    const auto m = raw_thermal(flight_.frames[usable[k * usable.size() / take]], why);
    if (m && (out.empty() || (m->size() == out.front().size() && m->type() == out.front().type()))) out.push_back(*m);
  }
  return out;
}

void FrameSource::prepare() {
  if (flight_.kind == "video") {
    thermal_video_ = std::make_unique<cv::VideoCapture>(open_video(flight_.thermal_video));
    if (!thermal_video_->isOpened()) throw InputError(flight_.thermal_video.string() + ": not a video OpenCV can read");
    const double fps = thermal_video_->get(cv::CAP_PROP_FPS);
    if (!(fps > 0 && fps < 10'000)) throw InputError(flight_.thermal_video.string() + ": the video gives no frame rate");
    if (!flight_.colour_video.empty()) {
      colour_video_ = std::make_unique<cv::VideoCapture>(open_video(flight_.colour_video));
      if (!colour_video_->isOpened()) throw InputError(flight_.colour_video.string() + ": not a video OpenCV can read");
    }
    if (!flight_.telemetry) throw InputError("a video flight needs its telemetry");
  }
  const bool need_mask = flight_.thermal.mask == "auto";
  const bool need_palette = flight_.thermal.encoding == ThermalEncoding::palette;
  std::vector<cv::Mat> samples;
  if (need_mask || need_palette) samples = sample_thermal(std::max(kPaletteFrames, kOverlayFrames));
  if ((need_mask || need_palette) && samples.empty()) throw InputError("no thermal frame could be read");
  const cv::Size size = samples.empty() ? cv::Size() : samples.front().size();

  if (need_mask) {
    const OverlayMask found = find_overlay(samples);
    mask_ = found.mask;
    notes_.push_back("overlay mask found from " + std::to_string(samples.size()) + " frames: " +
                     std::to_string(found.static_pixels) + " burned-in pixels, " + std::to_string(found.border_rows) +
                     " letterbox rows, " + std::to_string(found.border_cols) + " pillarbox columns" +
                     (found.note.empty() ? "" : " (" + found.note + ")"));
  } else if (!flight_.thermal.mask.empty()) {
    if (size.area() == 0) {
      std::string why;
      for (const auto& r : flight_.frames)
        if (r.problem.empty())
          if (const auto m = raw_thermal(r, why)) {
            mask_ = read_mask(flight_.thermal.mask, m->size());
            break;
          }
    } else {
      mask_ = read_mask(flight_.thermal.mask, size);
    }
    notes_.push_back("overlay mask from " + flight_.thermal.mask);
  }
  if (!flight_.thermal.mask_rectangles.empty()) {
    cv::Size s = size;
    if (s.area() == 0 && flight_.thermal_camera.camera)
      s = {flight_.thermal_camera.camera->width_px(), flight_.thermal_camera.camera->height_px()};
    std::vector<cv::Rect> rects;
    for (const auto& r : flight_.thermal.mask_rectangles) rects.emplace_back(r[0], r[1], r[2], r[3]);
    const cv::Mat m = mask_of_rectangles(rects, s);
    mask_ = mask_.empty() ? m : (mask_ | m);
    notes_.push_back("overlay mask: " + std::to_string(rects.size()) + " rectangles from flight.json");
  }

  if (!mask_.empty() && cv::countNonZero(mask_) > 0.9 * static_cast<double>(mask_.total()))
    throw InputError("the overlay mask covers " + std::to_string(100 * cv::countNonZero(mask_) / mask_.total()) +
                     " % of the thermal frame: nothing would be left to search");
  if (need_palette) {
    if (flight_.thermal.palette == "auto") {
      std::vector<cv::Mat> bgr;
      for (const cv::Mat& m : samples) {
        if (m.channels() == 3) bgr.push_back(m);
        if (m.channels() == 4) {
          cv::Mat c;
          cv::cvtColor(m, c, cv::COLOR_BGRA2BGR);
          bgr.push_back(c);
        }
      }
      if (bgr.empty()) throw InputError("palette encoding, but the thermal frames are not colour images");
      palette_ = Palette::recover(bgr, mask_);
      double fit = 0;
      for (const cv::Mat& m : bgr) fit += palette_->mean_distance(m) / static_cast<double>(bgr.size());
      char text[160];
      std::snprintf(text, sizeof text, "thermal palette recovered from %zu frames (mean distance %.1f colour units)",
                    bgr.size(), fit);
      notes_.push_back(text);
    } else {
      palette_ = Palette::named(flight_.thermal.palette);
      notes_.push_back("thermal palette: " + flight_.thermal.palette);
    }
  }
}

std::optional<LoadedFrame> FrameSource::next() {
  LoadedFrame out;
  if (flight_.kind == "video") {
    cv::Mat raw;
    if (!thermal_video_->read(raw) || raw.empty()) return std::nullopt;
    out.index = video_frame_++;
    const double fps = thermal_video_->get(cv::CAP_PROP_FPS);
    out.record.t_s = static_cast<double>(out.index) / fps;
    out.record.source = flight_.thermal_video.filename().string() + " frame " + std::to_string(out.index);
    if (colour_video_) {
      if (!colour_video_->read(out.colour) || out.colour.empty()) {
        out.dropped = "missing image: " + flight_.colour_video.filename().string() + " has no frame " + std::to_string(out.index);
        return out;
      }
    }
    const double telemetry_t = out.record.t_s - flight_.time_offset_s;
    if (!flight_.telemetry->state_at(telemetry_t, flight_.max_telemetry_gap_s, out.record)) {
      out.dropped = out.record.problem + " (" + out.record.source + ")";
      return out;
    }
    std::string why;
    out.thermal = warmth(raw, why);
    if (!why.empty()) out.dropped = why + ": " + out.record.source;
  } else {
    if (next_ >= flight_.frames.size()) return std::nullopt;
    out.index = static_cast<std::int64_t>(next_);
    out.record = flight_.frames[next_++];
    if (!out.record.problem.empty()) {
      out.dropped = out.record.problem;
      return out;
    }
    std::string why;
    const auto raw = raw_thermal(out.record, why);
    if (!raw) {
      out.dropped = why;
      return out;
    }
    out.thermal = warmth(*raw, why);
    if (!why.empty()) {
      out.dropped = why + ": " + out.record.source + ", " + out.record.thermal_file.filename().string();
      return out;
    }
    if (!out.record.colour_file.empty()) {
      out.colour = read_image(out.record.colour_file, cv::IMREAD_COLOR, why);
      if (out.colour.empty()) {
        out.dropped = why + ": " + out.record.source + ": the colour image " + out.record.colour_file.string();
        return out;
      }
    }
  }
  // Each image as big as its camera says (a frame of another camera would be placed wrongly).
  auto fits = [&](const cv::Mat& m, const std::optional<CameraSource>& c, const char* what) {
    if (m.empty() || !c || !c->camera || (m.cols == c->camera->width_px() && m.rows == c->camera->height_px())) return true;
    out.dropped = std::string("wrong size: ") + out.record.source + ": the " + what + " image is " + size_text(m) +
                  ", its camera " + std::to_string(c->camera->width_px()) + "x" + std::to_string(c->camera->height_px());
    return false;
  };
  if (!fits(out.thermal, std::optional<CameraSource>(flight_.thermal_camera), "thermal") ||
      !fits(out.colour, flight_.colour_camera, "colour"))
    return out;
  if (!mask_.empty() && out.dropped.empty()) {
    if (mask_.size() != out.thermal.size()) {
      out.dropped = "wrong size: " + out.record.source + ": thermal frame is " + size_text(out.thermal) +
                    ", the overlay mask " + size_text(mask_);
      return out;
    }
    fill_masked(out.thermal, mask_);
  }
  return out;
}

}  // namespace sar::flight
