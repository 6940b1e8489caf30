// Palettes: built-in curves, recovery from images (minimum spanning tree of the colours held, its
// longest path), and a 64^3 lookup from colour to position along the curve.
#include <sar/flight/palette.hpp>
#include <sar/geo/error.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <array>
#include <map>
#include <queue>

namespace sar::flight {
namespace {

constexpr int kSamples = 256;      // colours of the resampled curve
constexpr int kLookupBits = 6;     // per channel in the lookup
constexpr int kRecoverBits = 5;    // per channel when recovering
constexpr std::size_t kMaxCells = 3000;

using Vec3 = cv::Vec3d;

double luminance(const Vec3& bgr) { return 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]; }

// The polyline through `points`, resampled to n points evenly spaced along its length.
std::vector<Vec3> resample(const std::vector<Vec3>& points, int n) {
  std::vector<double> along(points.size(), 0.0);
  for (std::size_t i = 1; i < points.size(); ++i) along[i] = along[i - 1] + cv::norm(points[i] - points[i - 1]);
  const double length = along.back();
  std::vector<Vec3> out;
  out.reserve(static_cast<std::size_t>(n));
  std::size_t seg = 1;
  for (int k = 0; k < n; ++k) {
    const double s = length * k / (n - 1);
    while (seg + 1 < points.size() && along[seg] < s) ++seg;
    const double span = along[seg] - along[seg - 1];
    const double w = span > 0 ? std::clamp((s - along[seg - 1]) / span, 0.0, 1.0) : 0.0;
    out.push_back(points[seg - 1] * (1 - w) + points[seg] * w);
  }
  return out;
}

std::vector<cv::Vec3b> from_rgb(std::initializer_list<std::array<int, 3>> rgb) {
  std::vector<cv::Vec3b> out;
  for (const auto& c : rgb)
    out.emplace_back(static_cast<uchar>(c[2]), static_cast<uchar>(c[1]), static_cast<uchar>(c[0]));
  return out;
}

}  // namespace

Palette::Palette(std::vector<cv::Vec3b> bgr_cold_to_warm) {
  if (bgr_cold_to_warm.size() < 2) throw InputError("palette: needs at least two colours");
  std::vector<Vec3> points;
  for (const auto& c : bgr_cold_to_warm) {
    const Vec3 p(c[0], c[1], c[2]);
    if (points.empty() || cv::norm(p - points.back()) > 1e-9) points.push_back(p);
  }
  if (points.size() < 2) throw InputError("palette: its colours are all the same");
  for (const Vec3& p : resample(points, kSamples))
    colours_.emplace_back(cv::saturate_cast<uchar>(p[0]), cv::saturate_cast<uchar>(p[1]),
                          cv::saturate_cast<uchar>(p[2]));
  build_lookup();
}

const std::vector<std::string>& Palette::names() {
  static const std::vector<std::string> n = {"ironbow", "white_hot", "black_hot", "rainbow", "arctic", "lava"};
  return n;
}

Palette Palette::named(const std::string& name) {
  if (name == "white_hot") return Palette(from_rgb({{0, 0, 0}, {255, 255, 255}}));
  if (name == "black_hot") return Palette(from_rgb({{255, 255, 255}, {0, 0, 0}}));
  if (name == "ironbow")
    return Palette(from_rgb({{0, 0, 0}, {30, 0, 90}, {110, 0, 150}, {180, 20, 130}, {225, 70, 50}, {245, 140, 0},
                             {255, 210, 40}, {255, 250, 210}}));
  if (name == "rainbow")
    return Palette(from_rgb({{20, 0, 80}, {0, 0, 255}, {0, 190, 255}, {0, 255, 110}, {190, 255, 0}, {255, 160, 0},
                             {255, 0, 0}}));
  if (name == "arctic")
    return Palette(from_rgb({{0, 0, 45}, {0, 60, 160}, {40, 150, 220}, {150, 200, 230}, {245, 215, 120},
                             {255, 245, 200}}));
  if (name == "lava")
    return Palette(from_rgb({{0, 0, 0}, {60, 0, 60}, {130, 20, 20}, {200, 80, 0}, {250, 180, 40}, {255, 255, 210}}));
  std::string all;
  for (const auto& n : names()) all += (all.empty() ? "" : ", ") + n;
  throw InputError("palette '" + name + "': not one of auto, " + all);
}

void Palette::build_lookup() {
  constexpr int side = 1 << kLookupBits;
  constexpr double cell = 256.0 / side;
  position_.assign(static_cast<std::size_t>(side) * side * side, 0);
  distance_.assign(position_.size(), 0);
  std::vector<Vec3> curve;
  for (const auto& c : colours_) curve.emplace_back(c[0], c[1], c[2]);
  // Most palettes brighten from cold to warm. Then brightness alone says where a colour lies
  // along the curve: JPEG keeps brightness at full resolution but blurs and coarsens colour, so
  // on real frames it places a pixel more surely than the nearest colour of the curve does.
  std::vector<double> luma;
  for (const Vec3& c : curve) luma.push_back(luminance(c));
  std::vector<double> envelope(luma.size());  // running maximum: monotone
  for (std::size_t k = 0; k < luma.size(); ++k) envelope[k] = k ? std::max(envelope[k - 1], luma[k]) : luma[k];
  bool brightens = luma.back() - luma.front() >= 64;
  for (std::size_t k = 0; k < luma.size() && brightens; ++k) brightens = luma[k] >= envelope[k] - 3.0;
  for (int b = 0; b < side; ++b)
    for (int g = 0; g < side; ++g)
      for (int r = 0; r < side; ++r) {
        const Vec3 p((b + 0.5) * cell - 0.5, (g + 0.5) * cell - 0.5, (r + 0.5) * cell - 0.5);
        double best = std::numeric_limits<double>::infinity();
        int at = 0;
        for (int k = 0; k < kSamples; ++k) {
          const Vec3 d = p - curve[static_cast<std::size_t>(k)];
          const double d2 = d.dot(d);
          if (d2 < best) {
            best = d2;
            at = k;
          }
        }
        if (brightens) {
          const double y = luminance(p);
          at = static_cast<int>(std::lower_bound(envelope.begin(), envelope.end(), y) - envelope.begin());
          at = std::clamp(at, 0, kSamples - 1);
        }
        const std::size_t i = (static_cast<std::size_t>(b) << (2 * kLookupBits)) | (g << kLookupBits) | r;
        position_[i] = static_cast<std::uint8_t>(at);
        distance_[i] = cv::saturate_cast<uchar>(std::sqrt(best));
      }
}

namespace {

cv::Mat per_pixel(const cv::Mat& bgr, const std::vector<std::uint8_t>& table) {
  if (bgr.type() != CV_8UC3) throw InputError("palette: the image is not 8-bit 3-channel");
  cv::Mat out(bgr.size(), CV_8UC1);
  constexpr int shift = 8 - kLookupBits;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < bgr.cols; ++x)
      o[x] = table[(static_cast<std::size_t>(in[x][0] >> shift) << (2 * kLookupBits)) |
                   ((in[x][1] >> shift) << kLookupBits) | (in[x][2] >> shift)];
  }
  return out;
}

}  // namespace

cv::Mat Palette::to_warmth(const cv::Mat& bgr) const { return per_pixel(bgr, position_); }
cv::Mat Palette::distance(const cv::Mat& bgr) const { return per_pixel(bgr, distance_); }
double Palette::mean_distance(const cv::Mat& bgr) const { return cv::mean(distance(bgr))[0]; }

Palette Palette::recover(const std::vector<cv::Mat>& images, const cv::Mat& ignore) {
  // 1. The colours the images hold, by 5-bit cell: how often, and their mean.
  constexpr int shift = 8 - kRecoverBits;
  std::map<int, std::pair<long, Vec3>> cells;
  long samples = 0;
  for (const cv::Mat& img : images) {
    if (img.type() != CV_8UC3) throw InputError("palette: a frame is not 8-bit 3-channel colour");
    const bool masked = !ignore.empty() && ignore.size() == img.size();
    const long pixels = static_cast<long>(img.total());
    const int step = static_cast<int>(std::max(1L, pixels / 300'000));
    for (int y = 0; y < img.rows; y += 1) {
      const cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
      for (int x = (y % step); x < img.cols; x += step) {
        if (masked && ignore.at<uchar>(y, x)) continue;
        const cv::Vec3b c = row[x];
        auto& cell = cells[((c[0] >> shift) << (2 * kRecoverBits)) | ((c[1] >> shift) << kRecoverBits) | (c[2] >> shift)];
        ++cell.first;
        cell.second += Vec3(c[0], c[1], c[2]);
        ++samples;
      }
    }
  }
  // 2. Leave out rare colours until few enough remain.
  double min_count = std::max(2.0, 2e-6 * static_cast<double>(samples));
  std::vector<Vec3> nodes;
  std::vector<double> weight;
  for (;;) {
    nodes.clear();
    weight.clear();
    for (const auto& [key, c] : cells)
      if (static_cast<double>(c.first) >= min_count) {
        nodes.push_back(c.second / static_cast<double>(c.first));
        weight.push_back(static_cast<double>(c.first));
      }
    if (nodes.size() <= kMaxCells) break;
    min_count *= 1.25;
  }
  if (nodes.size() < 8)
    throw InputError("palette: the frames hold only " + std::to_string(nodes.size()) +
                     " distinct colours; name the palette instead of auto");

  // 3. Where each colour lies along the curve: its distance from the curve's cold end through the
  // cloud, over each colour's nearest neighbours; the ends are the two colours farthest apart that
  // way. A wide band of colours (JPEG blurs colour) orders as a thin one does. JPEG's fringes
  // between unlike neighbours would be shortcuts: a colour much rarer than the colours nearest
  // it is left out first.
  constexpr std::size_t kNeighbours = 8;
  auto nearest = [&](const std::vector<Vec3>& pts, std::size_t i, std::size_t k) {
    std::vector<std::pair<double, std::size_t>> near;
    near.reserve(pts.size());
    for (std::size_t j = 0; j < pts.size(); ++j)
      if (j != i) near.push_back({cv::norm(pts[i] - pts[j]), j});
    k = std::min(k, near.size());
    std::partial_sort(near.begin(), near.begin() + static_cast<long>(k), near.end());
    near.resize(k);
    return near;
  };
  {
    std::vector<Vec3> kept_nodes;
    std::vector<double> kept_weight;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      double densest = 0;
      for (const auto& [d, j] : nearest(nodes, i, 12)) densest = std::max(densest, weight[j]);
      if (weight[i] >= 0.03 * densest) {
        kept_nodes.push_back(nodes[i]);
        kept_weight.push_back(weight[i]);
      }
    }
    nodes = std::move(kept_nodes);
    weight = std::move(kept_weight);
  }
  const std::size_t n = nodes.size();
  if (n < 8) throw InputError("palette: the frames hold too few distinct colours; name the palette instead of auto");
  std::vector<std::vector<std::pair<int, double>>> graph(n);
  for (std::size_t i = 0; i < n; ++i)
    for (const auto& [d, j] : nearest(nodes, i, kNeighbours)) {
      graph[i].push_back({static_cast<int>(j), d});
      graph[j].push_back({static_cast<int>(i), d});
    }
  auto distances_from = [&](std::size_t from) {
    std::vector<double> dist(n, std::numeric_limits<double>::infinity());
    using Item = std::pair<double, std::size_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    dist[from] = 0;
    queue.push({0, from});
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (d > dist[u]) continue;
      for (const auto& [v, c] : graph[u]) {
        const auto uv = static_cast<std::size_t>(v);
        if (d + c < dist[uv]) {
          dist[uv] = d + c;
          queue.push({d + c, uv});
        }
      }
    }
    return dist;
  };
  auto farthest = [&](const std::vector<double>& dist) {
    std::size_t far = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (std::isfinite(dist[i]) && (!std::isfinite(dist[far]) || dist[i] > dist[far])) far = i;
    return far;
  };
  const std::size_t densest = static_cast<std::size_t>(std::max_element(weight.begin(), weight.end()) - weight.begin());
  const std::size_t end_a = farthest(distances_from(densest));
  std::vector<double> along = distances_from(end_a);
  const std::size_t end_b = farthest(along);
  const double length = along[end_b];
  if (!(length > 0)) throw InputError("palette: the frames' colours do not spread along a curve");

  // 4. The curve: the mean colour at each step along it (so it runs through the middle of the
  // band), cold (dark) end first.
  std::vector<Vec3> sum(kSamples, Vec3(0, 0, 0));
  std::vector<double> mass(kSamples, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(along[i])) continue;  // a colour cut off from the cloud
    const auto k = static_cast<std::size_t>(std::clamp(along[i] / length * (kSamples - 1), 0.0, kSamples - 1.0));
    sum[k] += weight[i] * nodes[i];
    mass[k] += weight[i];
  }
  std::vector<Vec3> curve;
  for (int k = 0; k < kSamples; ++k)
    if (mass[static_cast<std::size_t>(k)] > 0) curve.push_back(sum[static_cast<std::size_t>(k)] / mass[static_cast<std::size_t>(k)]);
  if (curve.size() < 2) throw InputError("palette: the frames' colours do not spread along a curve");
  // Smoothed with a window that shrinks at the ends, so the ends stay where they are...
  std::vector<Vec3> smooth(curve.size());
  for (std::size_t i = 0; i < curve.size(); ++i) {
    const std::size_t half = std::min<std::size_t>({4, i, curve.size() - 1 - i});
    Vec3 acc(0, 0, 0);
    for (std::size_t j = i - half; j <= i + half; ++j) acc += curve[j];
    smooth[i] = acc / static_cast<double>(2 * half + 1);
  }
  // ...and each end carried out along its tangent to the farthest colour beyond it (a bin's mean
  // lies inside the bin, which would clip the coldest and warmest pixels).
  for (int end = 0; end < 2; ++end) {
    const std::size_t m = std::min<std::size_t>(8, smooth.size() - 1);
    const Vec3 tip = smooth.front(), inner = smooth[m];
    const double norm = cv::norm(tip - inner);
    if (norm > 1e-9) {
      const Vec3 t = (tip - inner) / norm;
      double reach = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (cv::norm(nodes[i] - tip) < 2 * norm) reach = std::max(reach, (nodes[i] - tip).dot(t));
      if (reach > 1) smooth.insert(smooth.begin(), tip + reach * t);
    }
    std::reverse(smooth.begin(), smooth.end());
  }
  if (smooth.size() < 2) throw InputError("palette: the frames' colours do not spread along a curve");
  if (luminance(smooth.front()) > luminance(smooth.back())) std::reverse(smooth.begin(), smooth.end());
  std::vector<cv::Vec3b> colours;
  for (const Vec3& p : smooth)
    colours.emplace_back(cv::saturate_cast<uchar>(p[0]), cv::saturate_cast<uchar>(p[1]), cv::saturate_cast<uchar>(p[2]));
  Palette palette(colours);

  // 5. Do the colours lie along it? A photograph's colours do not.
  double off = 0, total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Mat one(1, 1, CV_8UC3,
                      cv::Scalar(cv::saturate_cast<uchar>(nodes[i][0]), cv::saturate_cast<uchar>(nodes[i][1]),
                                 cv::saturate_cast<uchar>(nodes[i][2])));
    off += weight[i] * palette.distance(one).at<uchar>(0, 0);
    total += weight[i];
  }
  const double mean = off / total;
  if (mean > 35.0)
    throw InputError("palette: the frames' colours do not lie along one palette (mean distance " +
                     std::to_string(mean) + " colour units); name the palette or give grey frames");
  return palette;
}

}  // namespace sar::flight
