#include <sar/geo/error.hpp>
#include <sar/sim/pedestrians.hpp>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

namespace sar::sim {

std::optional<std::filesystem::path> vtest_avi() {
  std::vector<std::filesystem::path> candidates;
  if (const char* env = std::getenv("SAR_VTEST_AVI"); env && *env) candidates.emplace_back(env);
  candidates.emplace_back("/usr/share/doc/opencv-doc/examples/data/vtest.avi");
  // scripts/setup unpacks opencv-doc here when the image drops /usr/share/doc.
  candidates.emplace_back(std::filesystem::path(SAR_SOURCE_DIR) /
                          ".cache/opencv-doc/usr/share/doc/opencv-doc/examples/data/vtest.avi");
  for (const auto& c : candidates)
    if (std::filesystem::exists(c)) return c;
  return std::nullopt;
}

std::vector<PedestrianCrop> pedestrian_crops(const std::filesystem::path& video, int first, int count,
                                             int min_height_px, const std::function<bool(const cv::Mat&)>& accept) {
  // Two passes over the clip: a median background from 25 frames spread through it, then the
  // walkers frame by frame (the decoded clip would take a gigabyte).
  cv::VideoCapture cap(video.string());
  if (!cap.isOpened()) throw InputError(video.string() + ": cannot be opened as a video");
  const int total = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  const int stride = std::max(1, total / 25);
  std::vector<cv::Mat> samples;
  cv::Mat f;
  for (int i = 0; cap.grab(); ++i)  // grab decodes; only the samples need converting to BGR
    if (i % stride == 0 && cap.retrieve(f)) samples.push_back(f.clone());
  if (samples.empty()) throw InputError(video.string() + ": no frames could be decoded");
  cv::Mat background(samples[0].size(), CV_8UC3);
  std::vector<uchar> v(samples.size());
  for (int y = 0; y < background.rows; ++y)
    for (int x = 0; x < background.cols; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        for (std::size_t s = 0; s < samples.size(); ++s) v[s] = samples[s].at<cv::Vec3b>(y, x)[ch];
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        background.at<cv::Vec3b>(y, x)[ch] = v[v.size() / 2];
      }
  samples.clear();
  cap.open(video.string());
  // Two stages side by side: this thread decodes and cuts out the walkers, a second one asks
  // `accept` (a cascade: a third of the time) about each, in the order found. A walker is taken
  // or not before `accept` is asked (one crop per walker and second), so the crops are the same.
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<PedestrianCrop> waiting;
  bool cut_all = false;
  std::vector<PedestrianCrop> crops;
  std::exception_ptr accept_error, cut_error;  // each written by one thread only
  std::thread judge;
  if (accept)
    judge = std::thread([&] {
      for (;;) {
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return cut_all || !waiting.empty(); });
        if (waiting.empty()) return;
        PedestrianCrop c = std::move(waiting.front());
        waiting.pop_front();
        lock.unlock();
        try {
          if (!accept_error && accept(c.bgr)) crops.push_back(std::move(c));
        } catch (...) {
          accept_error = std::current_exception();
        }
      }
    });
  auto hand_on = [&](PedestrianCrop&& c) {
    if (!accept) {
      crops.push_back(std::move(c));
      return;
    }
    {
      std::lock_guard lock(mutex);
      waiting.push_back(std::move(c));
    }
    changed.notify_one();
  };
  std::vector<std::pair<int, cv::Rect>> accepted;  // frame and box of each crop taken
  try {
    for (int i = 0; i < first + count && cap.read(f); ++i) {
      if (i < first) continue;
      cv::Mat diff, grey, mask;
      cv::absdiff(f, background, diff);
      cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
      cv::threshold(grey, mask, 30, 255, cv::THRESH_BINARY);
      cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
      cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
      cv::Mat labels, stats, centroids;
      // BBDT: the same labels and statistics as the default (Spaghetti) algorithm, which takes
      // five times as long when asked for statistics (OpenCV 4.6: 5.4 against 1.0 ms on these masks).
      const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S, cv::CCL_BBDT);
      for (int id = 1; id < n; ++id) {
        const cv::Rect box(stats.at<int>(id, 0), stats.at<int>(id, 1), stats.at<int>(id, 2), stats.at<int>(id, 3));
        // A single walker: tall, about 2-4 times as high as wide.
        if (box.height < min_height_px || box.height < 2 * box.width || box.height > 4.5 * box.width) continue;
        // Wholly in the frame, and the whole body visible: every eighth of the height has walker
        // pixels across a good part of the width (a walker behind the sign post has a gap).
        if (box.x <= 0 || box.y <= 0 || box.br().x >= mask.cols || box.br().y >= mask.rows) continue;
        const cv::Mat walker = labels(box) == id;
        bool whole = static_cast<double>(stats.at<int>(id, cv::CC_STAT_AREA)) >= 0.35 * box.area();
        for (int band = 0; band < 8 && whole; ++band) {
          const int y0 = box.height * band / 8, y1 = box.height * (band + 1) / 8;
          const double fill = cv::countNonZero(walker.rowRange(y0, y1)) / static_cast<double>((y1 - y0) * box.width);
          whole = fill >= 0.15;
        }
        if (!whole) continue;
        // One crop per walker and second: the same walker a few frames on looks the same.
        bool seen = false;
        for (const auto& [frame, other] : accepted)
          seen = seen || (i - frame < 25 && (box & other).area() > 0);
        if (seen) continue;
        accepted.emplace_back(i, box);
        const int margin = box.height / 6;
        const cv::Rect padded = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
                                cv::Rect(0, 0, mask.cols, mask.rows);
        PedestrianCrop c;
        c.bgr = f(padded).clone();
        cv::compare(labels(padded), id, c.mask, cv::CMP_EQ);
        c.frame = i;
        hand_on(std::move(c));
      }
    }
  } catch (...) {
    cut_error = std::current_exception();  // the judge stops first
  }
  {
    std::lock_guard lock(mutex);
    cut_all = true;
  }
  changed.notify_one();
  if (judge.joinable()) judge.join();
  if (cut_error) std::rethrow_exception(cut_error);
  if (accept_error) std::rethrow_exception(accept_error);
  return crops;
}

std::function<bool(const cv::Mat&)> cascade_recognises(const std::filesystem::path& cascade_xml, int height_px) {
  auto cascade = std::make_shared<cv::CascadeClassifier>();
  if (!std::filesystem::exists(cascade_xml) || !cascade->load(cascade_xml.string()))
    throw InputError(cascade_xml.string() + ": not a loadable OpenCV cascade (opencv-data)");
  return [cascade, height_px](const cv::Mat& bgr) {
    cv::Mat grey, small;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Rect> hits;
    cascade->detectMultiScale(grey, hits, 1.1, 1);
    if (hits.empty()) return false;
    const double f = static_cast<double>(height_px) / grey.rows;
    cv::resize(grey, small, cv::Size(), f, f, cv::INTER_AREA);
    cascade->detectMultiScale(small, hits, 1.1, 1);
    return !hits.empty();
  };
}

std::vector<PedestrianCrop> recognisable_walkers(const std::filesystem::path& video,
                                                 const std::filesystem::path& cascade_dir) {
  return pedestrian_crops(video, 0, 1 << 20, 70, cascade_recognises(cascade_dir / "haarcascade_fullbody.xml"));
}

}  // namespace sar::sim
