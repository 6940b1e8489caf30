// Orthomosaic painting and frame sampling. The ground is painted once; a frame is one warp of the
// raster (plus blur, noise and gain), which is what makes whole missions cheap to simulate.
#include "sar/sim/render.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#if __has_include(<sys/mman.h>)
#include <sys/mman.h>
#endif

#include "sar/geo/error.hpp"
#include "sar/geo/numbers.hpp"
#include "sar/geo/projection.hpp"

namespace sar::sim {
namespace {

// A world larger than the pixel budget is painted coarser, down to 0.12 m (a 1.2 km square at
// 100 Mpx), rather than refused: six bodies of a 30 m area were found in 24 of 24 flights (4 seeds)
// at 5 cm and at 0.1 m, 23 at 0.15 m, 19 at 0.24 m.
constexpr double kCoarsestResolution_m = 0.12;
constexpr double kWidestWorld_m = 5000.0;  // a side beyond this is a slip (a body typed 0.3 deg off)

struct DistractorLook {
  cv::Scalar bgr;
  bool round;
};

DistractorLook look(DistractorKind k) {
  switch (k) {
    case DistractorKind::Car:
      return {{40, 30, 150}, false};
    case DistractorKind::Animal:
      return {{40, 70, 110}, true};
    case DistractorKind::WarmRoof:
      return {{50, 50, 150}, false};
    case DistractorKind::Fire:
      return {{30, 140, 250}, true};
    case DistractorKind::Vent:
      return {{150, 150, 150}, false};
  }
  return {{128, 128, 128}, false};
}

// A world raster (hundreds of megabytes) on transparent huge pages where the kernel offers them
// (THP in "madvise" mode, as on this machine): the first touch of 250 MB in 4 KiB pages took up to a
// second on this virtual machine, in 2 MiB pages a few percent of that. The ortho's rasters and their
// temporaries are made with it; OpenCV writes into an output of the right size and type in place.
cv::Mat raster_mat(cv::Size size, int type) {
  cv::Mat m(size, type);
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(m.data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(m.data) + m.total() * m.elemSize()) & ~(kHuge - 1);
  if (end > begin) (void)::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // a hint only
#endif
  return m;
}

// Smooth N(0, 1) texture: coarse noise upsampled (patches of grass, stains on asphalt) plus fine grain.
cv::Mat texture(cv::Size size, std::mt19937& rng, double coarse_px) {
  const cv::Size small(std::max(2, static_cast<int>(size.width / coarse_px)),
                       std::max(2, static_cast<int>(size.height / coarse_px)));
  cv::Mat coarse(small, CV_32F), fine = raster_mat(size, CV_32F), out = raster_mat(size, CV_32F);
  cv::theRNG().state = rng();
  cv::randn(coarse, 0.0, 0.8);
  cv::resize(coarse, out, size, 0, 0, cv::INTER_LINEAR);
  cv::randn(fine, 0.0, 0.6);
  out += fine;
  return out;
}

// Every ring of the polygon (outer, then its holes): cv::fillPoly leaves a hole's inside unfilled.
std::vector<std::vector<cv::Point>> raster_polygon(const geo::Polygon& polygon, const Orthomosaic& o,
                                                   int shift) {
  std::vector<std::vector<cv::Point>> rings;
  auto add = [&](const auto& ring) {
    std::vector<cv::Point>& pts = rings.emplace_back();
    for (const auto& p : ring) {
      const Eigen::Vector2d r = o.to_raster(p.y(), p.x());
      pts.emplace_back(static_cast<int>(std::lround(r.x() * (1 << shift))),
                       static_cast<int>(std::lround(r.y() * (1 << shift))));
    }
  };
  add(polygon.outer());
  for (const auto& hole : polygon.inners()) add(hole);
  return rings;
}

}  // namespace

RenderProfile realistic_profile() {
  RenderProfile p;
  p.render.halo_gain = 0.25;
  p.thermal_smear_s = 0.012;
  p.colour_exposure_s = 0.004;
  return p;
}

Orthomosaic::Orthomosaic(const World& world, const std::vector<PedestrianCrop>& crops, OrthoConfig config)
    : Orthomosaic(world, config) {
  paint_bodies(world, crops);
}

Orthomosaic::Orthomosaic(const World& world, OrthoConfig config) : config_(config) {
  double min_n = 0, max_n = 0, min_e = 0, max_e = 0;
  double farthest_m = 0;  // from the origin: what to name when the world is too large to paint
  std::string farthest = "the origin";
  auto grow = [&](double n, double e, const std::string& what) {
    min_n = std::min(min_n, n), max_n = std::max(max_n, n), min_e = std::min(min_e, e),
    max_e = std::max(max_e, e);
    if (std::hypot(n, e) > farthest_m) farthest_m = std::hypot(n, e), farthest = what;
  };
  for (std::size_t i = 0; i < world.cover.size(); ++i)
    for (const auto& p : world.cover[i].polygon.outer())
      grow(p.y(), p.x(), "cover[" + std::to_string(i) + "]");
  for (std::size_t i = 0; i < world.bodies.size(); ++i)
    grow(world.bodies[i].position_ne_m.x(), world.bodies[i].position_ne_m.y(),
         "bodies[" + std::to_string(i) + "]");
  for (std::size_t i = 0; i < world.distractors.size(); ++i)
    grow(world.distractors[i].position_ne_m.x(), world.distractors[i].position_ne_m.y(),
         "distractors[" + std::to_string(i) + "]");
  min_n -= config.margin_m, max_n += config.margin_m, min_e -= config.margin_m, max_e += config.margin_m;
  const double fitting_m = std::sqrt((max_e - min_e) * (max_n - min_n) / config.pixel_budget) * 1.01;
  if (fitting_m > kCoarsestResolution_m || std::max(max_n - min_n, max_e - min_e) > kWidestWorld_m)
    throw InputError("world: " + geo::format_number(std::round(max_n - min_n)) + " m x " +
                     geo::format_number(std::round(max_e - min_e)) + " m to paint (" + farthest + " lies " +
                     geo::format_number(std::round(farthest_m)) +
                     " m from the origin): more than the simulator paints (" +
                     geo::format_number(config.pixel_budget / 1e6) + " Mpx at up to " +
                     geo::format_number(kCoarsestResolution_m) + " m, a side of up to " +
                     geo::format_number(kWidestWorld_m / 1000) + " km): make the world smaller");
  config_.resolution_m = std::max(config.resolution_m, fitting_m);
  const double res = config_.resolution_m;
  const double cols_px = std::ceil((max_e - min_e) / res) + 1, rows_px = std::ceil((max_n - min_n) / res) + 1;
  const int cols = static_cast<int>(cols_px), rows = static_cast<int>(rows_px);
  north0_m_ = max_n;
  east0_m_ = min_e;
  std::mt19937 rng(world.seed * 2654435761u + 17u);

  // Ground: background class, then cover polygons in order, each with its texture. Colour goes
  // straight to 8 bits per channel (float channels of a whole world raster are gigabytes).
  const cv::Mat grain = texture({cols, rows}, rng, 40.0);
  std::vector<cv::Mat> bgr(3);
  for (auto& channel : bgr) channel = raster_mat({cols, rows}, CV_8U);
  temperature_ = raster_mat({cols, rows}, CV_32F);
  auto paint = [&](CoverClass c, const cv::Mat& mask, const cv::Rect& roi) {
    const CoverAppearance& a = appearance(c);
    const cv::Mat g = grain(roi);
    if (mask.empty()) {  // the background: straight into the rasters
      for (int k = 0; k < 3; ++k) {
        cv::Mat to = bgr[k](roi);
        g.convertTo(to, CV_8U, a.colour_sd, a.bgr[k]);
      }
      cv::Mat to = temperature_(roi);
      g.convertTo(to, CV_32F, a.temperature_sd_c, a.temperature_c);
      return;
    }
    cv::Mat channel;
    for (int k = 0; k < 3; ++k) {
      g.convertTo(channel, CV_8U, a.colour_sd, a.bgr[k]);
      channel.copyTo(bgr[k](roi), mask);
    }
    g.convertTo(channel, CV_32F, a.temperature_sd_c, a.temperature_c);
    channel.copyTo(temperature_(roi), mask);
  };
  paint(world.background, cv::Mat(), cv::Rect(0, 0, cols, rows));
  constexpr int kShift = 3;
  for (const auto& c : world.cover) {
    std::vector<std::vector<cv::Point>> rings = raster_polygon(c.polygon, *this, kShift);
    cv::Rect roi = cv::boundingRect(rings.front());
    roi = cv::Rect(roi.x >> kShift, roi.y >> kShift, (roi.width >> kShift) + 2, (roi.height >> kShift) + 2) &
          cv::Rect(0, 0, cols, rows);
    if (roi.empty()) continue;
    cv::Mat mask(roi.size(), CV_8U, cv::Scalar(0));
    for (auto& ring : rings)
      for (auto& p : ring) p = {p.x - (roi.x << kShift), p.y - (roi.y << kShift)};
    cv::fillPoly(mask, rings, cv::Scalar(255), cv::LINE_8, kShift);
    paint(c.cover, mask, roi);
  }
  // Four channels (the fourth unused): OpenCV samples 4-channel pixels in a third less time than
  // 3-channel ones, and every colour frame samples this raster.
  bgr.push_back(raster_mat(bgr[0].size(), CV_8U));
  bgr.back().setTo(255);
  colour_ = raster_mat(bgr[0].size(), CV_8UC4);
  cv::merge(bgr, colour_);

  // Distractors: shapes of their colour and temperature.
  for (const auto& d : world.distractors) {
    const Eigen::Vector2d c = to_raster(d.position_ne_m.x(), d.position_ne_m.y());
    const cv::RotatedRect shape(
        cv::Point2f(static_cast<float>(c.x()), static_cast<float>(c.y())),
        cv::Size2f(static_cast<float>(d.width_m / res), static_cast<float>(d.length_m / res)),
        static_cast<float>(d.heading_deg));
    const DistractorLook l = look(d.kind);
    // Outline in float, drawn with sub-pixel precision (shift), so positions hold to 1/8 pixel.
    constexpr int kSub = 3;
    std::vector<cv::Point> p;
    if (l.round) {
      for (int k = 0; k < 48; ++k) {
        const double a = 2 * M_PI * k / 48, h = d.heading_deg * M_PI / 180;
        const double x = 0.5 * d.width_m / res * std::cos(a), y = -0.5 * d.length_m / res * std::sin(a);
        p.emplace_back(
            static_cast<int>(std::lround((c.x() + x * std::cos(h) - y * std::sin(h)) * (1 << kSub))),
            static_cast<int>(std::lround((c.y() + x * std::sin(h) + y * std::cos(h)) * (1 << kSub))));
      }
    } else {
      cv::Point2f corners[4];
      shape.points(corners);
      for (const auto& q : corners)
        p.emplace_back(static_cast<int>(std::lround(q.x * (1 << kSub))),
                       static_cast<int>(std::lround(q.y * (1 << kSub))));
    }
    cv::fillConvexPoly(colour_, p, l.bgr, cv::LINE_AA, kSub);
    cv::fillConvexPoly(temperature_, p, cv::Scalar(d.temperature_c), cv::LINE_8, kSub);
  }
  halve_temperature();
}

void Orthomosaic::halve_temperature() {
  // An even number of rows and columns, so that INTER_AREA takes exact 2 x 2 means.
  const cv::Rect even(0, 0, temperature_.cols & ~1, temperature_.rows & ~1);
  temperature_half_ = raster_mat(cv::Size(even.width / 2, even.height / 2), CV_32F);
  cv::resize(temperature_(even), temperature_half_, temperature_half_.size(), 0, 0, cv::INTER_AREA);
}

void Orthomosaic::paint_bodies(const World& world, const std::vector<PedestrianCrop>& crops) {
  if (!world.bodies.empty() && crops.empty())
    throw InputError("rendering bodies needs walker crops (vtest.avi from opencv-doc; run scripts/setup)");
  const OrthoConfig& config = config_;
  const double res = config.resolution_m;
  const int cols = colour_.cols, rows = colour_.rows;
  // Bodies: a walker scaled to the body length, head towards the heading, pasted through its mask.
  for (std::size_t i = 0; i < world.bodies.size(); ++i) {
    const Body& b = world.bodies[i];
    const PedestrianCrop& crop = crops[i % crops.size()];
    const cv::Rect extent = cv::boundingRect(crop.mask);
    if (extent.height < 2) continue;
    const double scale = config.body_length_m / res / extent.height;
    const cv::Point2f centre(extent.x + extent.width / 2.0f, extent.y + extent.height / 2.0f);
    const Eigen::Vector2d at = to_raster(b.position_ne_m.x(), b.position_ne_m.y());
    const int half = static_cast<int>(std::ceil(config.body_length_m / res)) + 2;
    const cv::Rect roi = cv::Rect(static_cast<int>(at.x()) - half, static_cast<int>(at.y()) - half,
                                  2 * half + 1, 2 * half + 1) &
                         cv::Rect(0, 0, cols, rows);
    if (roi.empty()) continue;
    // Clockwise heading from north = clockwise on a north-up raster = negative OpenCV angle.
    cv::Mat m = cv::getRotationMatrix2D(centre, -b.heading_deg, scale);
    m.at<double>(0, 2) += at.x() - roi.x - centre.x;
    m.at<double>(1, 2) += at.y() - roi.y - centre.y;
    cv::Mat body, mask;
    cv::warpAffine(crop.bgr, body, m, roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::warpAffine(crop.mask, mask, m, roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    cv::cvtColor(body, body, cv::COLOR_BGR2BGRA);
    body.copyTo(colour_(roi), mask);
    temperature_(roi).setTo(b.temperature_c, mask);

    // The same walker for the colour frames, at the crop's own resolution.
    const double s = config.body_length_m / extent.height, h = geo::deg_to_rad(b.heading_deg);
    const double cx = centre.x, cy = centre.y;
    BodySprite sprite;
    sprite.bgr = crop.bgr;
    // The colour sprite keeps the street the walker was filmed on: the cascades were trained on
    // people in their surroundings, and cut-outs on grass are rarely classified (tests/sim).
    sprite.mask = cv::Mat(crop.bgr.size(), CV_8U, cv::Scalar(255));
    // Head (crop up) along the heading; crop right is the heading turned 90 deg clockwise.
    sprite.crop_to_local << -s * std::sin(h), -s * std::cos(h), b.position_ne_m.x() + s * (std::sin(h) * cx + std::cos(h) * cy),
        s * std::cos(h), -s * std::sin(h), b.position_ne_m.y() + s * (-std::cos(h) * cx + std::sin(h) * cy), 0, 0, 1;
    sprite.position_ne_m = b.position_ne_m;
    sprite.radius_m = s * std::hypot(crop.bgr.cols, crop.bgr.rows);
    sprites_.push_back(std::move(sprite));
  }
  halve_temperature();
}

Eigen::Vector2d Orthomosaic::to_raster(double north_m, double east_m) const {
  return {(east_m - east0_m_) / config_.resolution_m, (north0_m_ - north_m) / config_.resolution_m};
}

Eigen::Matrix3d Orthomosaic::raster_to_local() const {
  Eigen::Matrix3d a;
  a << 0, -config_.resolution_m, north0_m_, config_.resolution_m, 0, east0_m_, 0, 0, 1;
  return a;
}

// ---------------------------------------------------------------------------------------------

Renderer::Renderer(const Orthomosaic& ortho, const World& world, RenderConfig config, std::uint32_t seed)
    : ortho_(ortho), ground_down_m_(-world.ground_height_m), terrain_(world.terrain), config_(config), rng_(seed) {}

double Renderer::ground_down_at(const Eigen::Vector2d& ne_m) const {
  if (!terrain_) return ground_down_m_;
  const double up = terrain_->height_up_m(ne_m.x(), ne_m.y());
  return std::isfinite(up) ? -up : ground_down_m_;
}

namespace {

// A view's raster positions are computed on a lattice every kLatticeStep pixels and resized to every
// pixel (cv::resize, bilinear), then sampled with cv::remap. Node (i, j) sits at the image pixel
// ((i - 0.5) kLatticeStep - 0.5, (j - 0.5) kLatticeStep - 0.5), where resize's pixel-centre
// convention puts it, so the resized map's pixel q is image pixel q - kLatticeStep; the ring of
// nodes outside the image keeps resize from clamping at the edges.
constexpr int kLatticeStep = 8;

cv::Size lattice_size(const cv::Size& image) {
  return {(image.width + kLatticeStep - 1) / kLatticeStep + 2, (image.height + kLatticeStep - 1) / kLatticeStep + 2};
}

Eigen::Vector2d lattice_pixel(int i, int j) {
  return {(i - 0.5) * kLatticeStep - 0.5, (j - 0.5) * kLatticeStep - 0.5};
}

// The per-pixel map of `image` size, a view into `scratch`. With `missed_rays`, pixels next to a
// NaN node (a ray that missed) get a position far outside the raster, so they show the border.
cv::Mat per_pixel_map(const cv::Mat& lattice, const cv::Size& image, cv::Mat& scratch, bool missed_rays) {
  cv::resize(lattice, scratch, cv::Size(lattice.cols * kLatticeStep, lattice.rows * kLatticeStep), 0, 0,
             cv::INTER_LINEAR);
  if (missed_rays) {
    cv::Mat values = scratch.reshape(1);
    cv::patchNaNs(values, -1e6);
  }
  return scratch(cv::Rect(kLatticeStep, kLatticeStep, image.width, image.height));
}

// Raster pixels per image pixel when the view maps image to raster as a similarity (equal scale
// along both image axes, at right angles, the same at the centre and the corners to 10 % and 0.1 rad
// of shear): nullopt otherwise.
std::optional<double> similarity_scale(const geo::Camera& camera, const Eigen::Matrix3d& normalised_to_raster) {
  const double w = camera.width_px() - 2.0, h = camera.height_px() - 2.0;
  double lo = 1e300, hi = 0, centre = 0;
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(0.5 * w, 0.5 * h), Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0),
                                   Eigen::Vector2d(0, h), Eigen::Vector2d(w, h)}) {
    Eigen::Vector2d r[3];
    const Eigen::Vector2d q[3] = {p, p + Eigen::Vector2d(1, 0), p + Eigen::Vector2d(0, 1)};
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d v = normalised_to_raster * camera.undistort_to_normalized(q[i]).homogeneous();
      if (v.z() <= 0) return std::nullopt;
      r[i] = v.hnormalized();
    }
    const Eigen::Vector2d dx = r[1] - r[0], dy = r[2] - r[0];
    const double lx = dx.norm(), ly = dy.norm();
    if (std::abs(dx.dot(dy)) > 0.1 * lx * ly) return std::nullopt;
    lo = std::min({lo, lx, ly}), hi = std::max({hi, lx, ly});
    if (centre == 0) centre = 0.5 * (lx + ly);
  }
  if (!(lo > 0) || hi > 1.1 * lo) return std::nullopt;
  return centre;
}

}  // namespace

cv::Mat Renderer::sample_terrain(const cv::Mat& raster, const Eigen::Matrix3d& to_ortho, const geo::Camera& camera,
                                 const geo::CameraPose& pose, int border_type, const cv::Scalar& border) {
  // Rays cast (geo/, lens included) through the lattice's pixels, the raster position of each hit
  // interpolated bilinearly in between: the view of smooth terrain is smooth over a few pixels,
  // and a ray per pixel would cost 64 times more.
  const cv::Size size(camera.width_px(), camera.height_px());
  const cv::Size n = lattice_size(size);
  lattice_.create(n, CV_32FC2);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  bool missed = false;
  const Eigen::Matrix3d from_ortho = to_ortho.inverse();
  for (int j = 0; j < n.height; ++j)
    for (int i = 0; i < n.width; ++i) {
      const geo::GroundHit hit = geo::locate_on_terrain(camera, pose, lattice_pixel(i, j), *terrain_);
      cv::Vec2f& r = lattice_.at<cv::Vec2f>(j, i);
      if (!hit) {
        r = {std::nanf(""), std::nanf("")};
        missed = true;
        continue;
      }
      const Eigen::Vector2d q =
          (from_ortho * ortho_.to_raster(hit.point_ned_m.x(), hit.point_ned_m.y()).homogeneous()).hnormalized();
      r = {static_cast<float>(q.x()), static_cast<float>(q.y())};
      x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x());
      y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
    }
  const cv::Rect all(0, 0, raster.cols, raster.rows);
  cv::Rect roi(0, 0, 1, 1);
  if (x0 <= x1)
    roi = cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1.0, x0 - 4))),
                             static_cast<int>(std::floor(std::max(-1.0, y0 - 4)))),
                   cv::Point(static_cast<int>(std::ceil(std::min(1e9, x1 + 4))),
                             static_cast<int>(std::ceil(std::min(1e9, y1 + 4))))) &
          all;
  if (roi.empty()) roi = cv::Rect(0, 0, 1, 1);
  // The direction of the image's rows in the raster, at the centre.
  const cv::Vec2f& c0 = lattice_.at<cv::Vec2f>(n.height / 2, n.width / 2);
  const cv::Vec2f& c1 = lattice_.at<cv::Vec2f>(n.height / 2, n.width / 2 + 1);
  const bool transpose = std::abs(c1[1] - c0[1]) > std::abs(c1[0] - c0[0]);  // false when NaN
  const WindowView w = window(raster, roi, transpose, 0.0);
  const Eigen::Matrix3d from_raster = w.to_raster.inverse();
  for (int j = 0; j < n.height; ++j)
    for (int i = 0; i < n.width; ++i) {  // raster -> window; NaN stays NaN
      cv::Vec2f& r = lattice_.at<cv::Vec2f>(j, i);
      const Eigen::Vector3d q = from_raster * Eigen::Vector3d(r[0], r[1], 1.0);
      r = {static_cast<float>(q.x()), static_cast<float>(q.y())};
    }
  const cv::Mat map = per_pixel_map(lattice_, size, lattice_map_, missed);
  cv::Mat out;
  cv::remap(w.pixels, out, map, cv::noArray(), cv::INTER_LINEAR, border_type, border);
  return out;
}

Renderer::WindowView Renderer::window(const cv::Mat& raster, const cv::Rect& needed, bool transpose,
                                      double blur_sigma_px) {
  const cv::Rect all(0, 0, raster.cols, raster.rows);
  if (needed == all) return {raster, Eigen::Matrix3d::Identity(), false};  // a view to the horizon: no copy
  Window* w = &windows_[0];
  for (auto& c : windows_) {
    if (c.raster == raster.data) {
      w = &c;
      break;
    }
    if (c.used < w->used) w = &c;
  }
  w->used = ++windows_used_;
  if (w->raster != raster.data || w->transposed != transpose || w->blur_sigma_px != blur_sigma_px ||
      (needed & w->roi) != needed) {
    // A quarter of the view's extent on each side: a second or more of flight before the next copy.
    const int margin = std::max(needed.width, needed.height) / 4;
    w->raster = raster.data;
    w->transposed = transpose;
    w->roi = cv::Rect(needed.x - margin, needed.y - margin, needed.width + 2 * margin, needed.height + 2 * margin) & all;
    w->blur_sigma_px = blur_sigma_px;
    if (transpose)
      cv::transpose(raster(w->roi), w->pixels);
    else
      raster(w->roi).copyTo(w->pixels);
    optics_blur(w->pixels, blur_sigma_px);
  }
  // The frame is the one a copy of `needed` alone gives: `needed` holds every position the view
  // samples, and where it was clipped at the raster's edge the window shares that edge.
  Eigen::Matrix3d to_raster;
  if (transpose)
    to_raster << 0, 1, w->roi.x, 1, 0, w->roi.y, 0, 0, 1;
  else
    to_raster << 1, 0, w->roi.x, 0, 1, w->roi.y, 0, 0, 1;
  return {w->pixels, to_raster, blur_sigma_px > 0};
}

cv::Mat Renderer::sample(const cv::Mat& raster, const Eigen::Matrix3d& to_ortho, const geo::Camera& camera,
                         const geo::CameraPose& pose, int border_type, const cv::Scalar& border, double blur_sigma_px,
                         bool* ground_blurred) {
  if (ground_blurred) *ground_blurred = false;
  if (terrain_) return sample_terrain(raster, to_ortho, camera, pose, border_type, border);
  // Local ground (north, east, 1) -> optical ray: R^T [e1 e2 (d0 e3 - C)].
  const Eigen::Matrix3d rt = pose.rotation_ned_from_optical().transpose();
  Eigen::Matrix3d g;
  g.col(0) = rt.col(0);
  g.col(1) = rt.col(1);
  g.col(2) = rt * (Eigen::Vector3d(0, 0, ground_down_m_) - pose.position_ned_m);
  Eigen::Matrix3d raster_to_normalised = g * ortho_.raster_to_local() * to_ortho;
  const geo::CameraIntrinsics& k = camera.intrinsics();
  const cv::Size size(k.width_px, k.height_px);
  // Sample from the part of the raster the view covers, copied out (window()): a rotated view walks
  // across raster rows, and a few megabytes in cache are read many times faster than a huge raster.
  const Eigen::Matrix3d normalised_to_raster = raster_to_normalised.inverse();
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (int i = 0; i <= 4; ++i)
    for (int j = 0; j <= 4; ++j) {
      if (i > 0 && i < 4 && j > 0 && j < 4) continue;  // the border is enough
      const Eigen::Vector2d n =
          camera.undistort_to_normalized({(k.width_px - 1) * i / 4.0, (k.height_px - 1) * j / 4.0});
      const Eigen::Vector3d r = normalised_to_raster * Eigen::Vector3d(n.x(), n.y(), 1.0);
      if (r.z() <= 0) {  // a corner above the horizon: the whole raster may be in view
        x0 = y0 = -1e300;
        x1 = y1 = 1e300;
        continue;
      }
      x0 = std::min(x0, r.x() / r.z()), x1 = std::max(x1, r.x() / r.z());
      y0 = std::min(y0, r.y() / r.z()), y1 = std::max(y1, r.y() / r.z());
    }
  const cv::Rect all(0, 0, raster.cols, raster.rows);
  cv::Rect roi = all;
  if (x0 > -1e299) {
    const double margin = 4.0 + 0.05 * std::max(x1 - x0, y1 - y0);  // the lens bulges between samples
    roi = cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1.0, x0 - margin))),
                             static_cast<int>(std::floor(std::max(-1.0, y0 - margin)))),
                   cv::Point(static_cast<int>(std::ceil(std::min(1e9, x1 + margin))),
                             static_cast<int>(std::ceil(std::min(1e9, y1 + margin))))) &
          all;
  }
  if (roi.empty()) roi = cv::Rect(0, 0, 1, 1);
  bool transpose = false;  // do the image's rows run along the raster's columns (at the centre)?
  {
    const Eigen::Vector2d c(0.5 * (k.width_px - 1), 0.5 * (k.height_px - 1));
    const Eigen::Vector2d n0 = camera.undistort_to_normalized(c), n1 = camera.undistort_to_normalized(c + Eigen::Vector2d(1, 0));
    const Eigen::Vector3d r0 = normalised_to_raster * n0.homogeneous(), r1 = normalised_to_raster * n1.homogeneous();
    if (r0.z() > 0 && r1.z() > 0) {
      const Eigen::Vector2d d = r1.hnormalized() - r0.hnormalized();
      transpose = std::abs(d.y()) > std::abs(d.x());
    }
  }
  // The optics blur on the raster, once per kept window instead of on every frame, where the two
  // agree: through a similarity (a level nadir view, every pixel seeing a square of the same size)
  // blurring with the kernel scaled and then resampling is resampling and then blurring, up to the
  // rounding of the discrete kernels (a tenth of what the blur changes, on the finest texture).
  double raster_blur_px = 0;
  if (ground_blurred && blur_sigma_px > 0)
    if (const auto s = similarity_scale(camera, normalised_to_raster))
      raster_blur_px = blur_sigma_px * std::exp(0.02 * std::round(std::log(*s) / 0.02));  // 2 % steps, few re-blurs
  const WindowView win = window(raster, roi, transpose, raster_blur_px);
  if (ground_blurred) *ground_blurred = win.blurred;
  const cv::Mat& pixels = win.pixels;
  raster_to_normalised = raster_to_normalised * win.to_raster;
  cv::Mat out;
  if (!camera.has_distortion()) {
    Eigen::Matrix3d kmat;
    kmat << k.fx_px, 0, k.cx_px, 0, k.fy_px, k.cy_px, 0, 0, 1;
    const Eigen::Matrix3d h = kmat * raster_to_normalised;
    // The homography on the lattice, then a remap: warpPerspective divides per pixel, which cost
    // as much as the sampling itself. Over 8 px the projective map is linear to 1e-3 px (its
    // curvature is (tilt / f)^2).
    const cv::Size n = lattice_size(size);
    const Eigen::Matrix3d image_to_window = h.inverse();
    lattice_.create(n, CV_32FC2);
    bool in_front = true;
    for (int j = 0; j < n.height && in_front; ++j)
      for (int i = 0; i < n.width; ++i) {
        const Eigen::Vector3d q = image_to_window * lattice_pixel(i, j).homogeneous();
        if (q.z() <= 0) {  // the horizon in view: the lattice would interpolate across it
          in_front = false;
          break;
        }
        lattice_.at<cv::Vec2f>(j, i) = {static_cast<float>(q.x() / q.z()), static_cast<float>(q.y() / q.z())};
      }
    if (!in_front) {
      cv::Mat hm(3, 3, CV_64F);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) hm.at<double>(r, c) = h(r, c);
      cv::warpPerspective(pixels, out, hm, size, cv::INTER_LINEAR, border_type, border);
      return out;
    }
    cv::remap(pixels, out, per_pixel_map(lattice_, size, lattice_map_, false), cv::noArray(), cv::INTER_LINEAR, border_type,
              border);
    return out;
  }
  // A distorting lens: each pixel's undistorted direction (computed once per camera), then the
  // inverse homography to the raster, then a remap.
  auto it = std::find_if(undistorted_.begin(), undistorted_.end(), [&](const Undistorted& u) {
    return u.k.fx_px == k.fx_px && u.k.cx_px == k.cx_px && u.k.distortion == k.distortion &&
           u.k.width_px == k.width_px;
  });
  if (it == undistorted_.end()) {
    Undistorted u{k, cv::Mat(size, CV_32FC2)};
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const Eigen::Vector2d n = camera.undistort_to_normalized({x, y});
        u.xy.at<cv::Vec2f>(y, x) = {static_cast<float>(n.x()), static_cast<float>(n.y())};
      }
    undistorted_.push_back(std::move(u));
    it = undistorted_.end() - 1;
  }
  const Eigen::Matrix3d inv = raster_to_normalised.inverse();
  cv::Mat im(3, 3, CV_64F), map;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) im.at<double>(r, c) = inv(r, c);
  cv::perspectiveTransform(it->xy, map, im);
  cv::remap(pixels, out, map, cv::noArray(), cv::INTER_LINEAR, border_type, border);
  return out;
}

cv::Mat Renderer::noise(cv::Mat& bank, int type, double sd, cv::Size size) {
  // Drawn once, an eighth larger than the frame each way; each frame takes a window at a random
  // offset (of about 7000). Windows at different offsets are independent pixel by pixel, and a bank
  // this small stays in cache from frame to frame (one of four times the frame's area took 2.5
  // times as long to add, with the cache cold between frames).
  const cv::Size want(size.width + std::max(1, size.width / 8), size.height + std::max(1, size.height / 8));
  if (bank.rows < want.height || bank.cols < want.width) {
    bank.create(want, type);
    cv::theRNG().state = rng_();
    cv::randn(bank, 0.0, sd);
  }
  std::uniform_int_distribution<int> ox(0, bank.cols - size.width), oy(0, bank.rows - size.height);
  return bank(cv::Rect(ox(rng_), oy(rng_), size.width, size.height));
}

double Renderer::finest_step_px(const geo::Camera& camera, const geo::CameraPose& pose) const {
  const double w = camera.width_px() - 2.0, h = camera.height_px() - 2.0;
  double finest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(0, h),
                                   Eigen::Vector2d(w, h), Eigen::Vector2d(0.5 * w, 0.5 * h)}) {
    auto hit = [&](const Eigen::Vector2d& q) {
      return terrain_ ? geo::locate_on_terrain(camera, pose, q, *terrain_)
                      : geo::locate_on_plane(camera, pose, q, geo::Plane::level(ground_down_m_));
    };
    const geo::GroundHit at = hit(p), right = hit(p + Eigen::Vector2d(1, 0)), down = hit(p + Eigen::Vector2d(0, 1));
    if (!at || !right || !down) continue;
    finest = std::min({finest, (right.point_ned_m - at.point_ned_m).head<2>().norm(),
                       (down.point_ned_m - at.point_ned_m).head<2>().norm()});
  }
  return finest / ortho_.resolution_m();
}

void Renderer::draw_bodies(cv::Mat& img, const geo::Camera& camera, const geo::CameraPose& pose,
                           double blur_sigma_px) const {
  const Eigen::Matrix3d rt = pose.rotation_ned_from_optical().transpose();
  Eigen::Matrix3d g;  // local ground (north, east, 1) -> optical ray, on the level plane at the body
  g.col(0) = rt.col(0);
  g.col(1) = rt.col(1);
  const geo::CameraIntrinsics& k = camera.intrinsics();
  Eigen::Matrix3d kmat;
  kmat << k.fx_px, 0, k.cx_px, 0, k.fy_px, k.cy_px, 0, 0, 1;
  const cv::Rect frame(0, 0, img.cols, img.rows);
  for (const auto& b : ortho_.body_sprites()) {
    g.col(2) = rt * (Eigen::Vector3d(0, 0, ground_down_at(b.position_ne_m)) - pose.position_ned_m);
    const Eigen::Vector3d c = g * Eigen::Vector3d(b.position_ne_m.x(), b.position_ne_m.y(), 1.0);
    if (c.z() <= 0) continue;  // behind the camera
    Eigen::Matrix3d h = kmat * g * b.crop_to_local;
    // A distorting lens moves the body as a whole: shift it to where the lens puts its centre.
    if (camera.has_distortion()) {
      const auto d = camera.distort_from_normalized({c.x() / c.z(), c.y() / c.z()});
      const Eigen::Vector3d u = kmat * (c / c.z());
      Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
      shift(0, 2) = d.x() - u.x();
      shift(1, 2) = d.y() - u.y();
      h = shift * h;
    }
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    bool behind = false;
    for (const auto& q : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(b.bgr.cols, 0, 1),
                          Eigen::Vector3d(0, b.bgr.rows, 1), Eigen::Vector3d(b.bgr.cols, b.bgr.rows, 1)}) {
      const Eigen::Vector3d p = h * q;
      if (p.z() <= 0) behind = true;
      x0 = std::min(x0, p.x() / p.z()), x1 = std::max(x1, p.x() / p.z());
      y0 = std::min(y0, p.y() / p.z()), y1 = std::max(y1, p.y() / p.z());
    }
    if (behind || x1 < 0 || y1 < 0 || x0 >= img.cols || y0 >= img.rows || x1 - x0 > img.cols) continue;
    const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                                  cv::Point(static_cast<int>(std::ceil(x1)) + 1, static_cast<int>(std::ceil(y1)) + 1)) &
                         frame;
    if (roi.width < 2 || roi.height < 2) continue;
    cv::Mat hm(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q) hm.at<double>(r, q) = h(r, q) - (r < 2 ? (r == 0 ? roi.x : roi.y) * h(2, q) : 0.0);
    cv::Mat body, mask;
    cv::warpPerspective(b.bgr, body, hm, roi.size(), cv::INTER_AREA, cv::BORDER_CONSTANT);
    cv::warpPerspective(b.mask, mask, hm, roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    body.copyTo(img(roi), mask);
    if (blur_sigma_px > 0) {
      // The body and the ground within the kernel's reach of it, blurred together: the edge mixes
      // the two as the optics do, and the ground further out keeps the blur it already has.
      const int reach = std::max(1, static_cast<int>(std::lround(2.0 * blur_sigma_px)));
      const cv::Rect outer = cv::Rect(roi.x - reach, roi.y - reach, roi.width + 2 * reach, roi.height + 2 * reach) & frame;
      cv::Mat region = img(outer).clone(), near(outer.size(), CV_8U, cv::Scalar(0));
      optics_blur(region, blur_sigma_px);
      mask.copyTo(near(roi - outer.tl()));
      cv::dilate(near, near, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * reach + 1, 2 * reach + 1)));
      region.copyTo(img(outer), near);
    }
  }
}

void Renderer::smear(cv::Mat& img, const geo::Camera& camera, const geo::CameraPose& pose,
                     const Exposure& exposure) const {
  // The motion of the image centre's ground point between the start of the exposure and the frame:
  // a line kernel along it (vibration and turns dominate; the whole frame moves nearly alike).
  const Eigen::Vector2d centre(0.5 * (camera.width_px() - 1), 0.5 * (camera.height_px() - 1));
  const geo::GroundHit hit = terrain_ ? geo::locate_on_terrain(camera, pose, centre, *terrain_)
                                      : geo::locate_on_plane(camera, pose, centre, geo::Plane::level(ground_down_m_));
  if (!hit) return;
  const auto before = geo::project_to_pixel(camera, exposure.start, hit.point_ned_m);
  if (!before) return;
  const Eigen::Vector2d d = *before - centre;
  const double length_px = d.norm();
  if (length_px < 0.5 || length_px > 40.0) return;
  const int size = 2 * static_cast<int>(std::ceil(length_px)) + 1;
  cv::Mat kernel(size, size, CV_32F, cv::Scalar(0));
  const cv::Point2d c(size / 2, size / 2);
  // A point now at x was at x + u d (u from 1 to 0) during the exposure, so pixel x gathered what
  // the final view shows at x - u d: filter2D correlates, so the taps lie on the -d side.
  cv::line(kernel, c, c - cv::Point2d(d.x(), d.y()), cv::Scalar(1.0), 1, cv::LINE_AA);
  kernel /= cv::sum(kernel)[0];
  cv::filter2D(img, img, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
}

void Renderer::optics_blur(cv::Mat& img, double sigma_px) const {
  // The kernel reaches 2 sigma (rounded): OpenCV's automatic size for 8-bit images goes to 3 sigma,
  // and at the optics' 0.7 px that is a 5-tap kernel whose outer taps hold 1 % of the weight.
  if (sigma_px <= 0) return;
  const int k = 2 * std::max(1, static_cast<int>(std::lround(2.0 * sigma_px))) + 1;
  cv::GaussianBlur(img, img, cv::Size(k, k), sigma_px);
}

cv::Mat Renderer::colour(const geo::Camera& camera, const geo::CameraPose& pose, const Exposure* exposure) {
  cv::Mat img;
  bool ground_blurred = false;
  cv::cvtColor(sample(ortho_.colour(), Eigen::Matrix3d::Identity(), camera, pose, cv::BORDER_REPLICATE, {},
                      config_.optics_blur_px, &ground_blurred),
               img, cv::COLOR_BGRA2BGR);
  draw_bodies(img, camera, pose, ground_blurred ? config_.optics_blur_px : 0.0);
  if (exposure) smear(img, camera, pose, *exposure);  // the smear and the optics blur commute
  if (!ground_blurred) optics_blur(img, config_.optics_blur_px);
  if (config_.colour_noise_sd > 0) {
    // The signed noise as two unsigned banks (its positive and its negative part, one of them 0 at
    // each pixel): two saturating 8-bit passes give the same image as one 16-bit add at a third of
    // its cost, and as cv::addWeighted with a bank offset by 128 at less than half of its cost.
    const cv::Mat window = noise(noise_bank_bgr_, CV_16SC3, config_.colour_noise_sd, img.size());  // (re)draws a small bank
    if (noise_pos_bgr_.size() != noise_bank_bgr_.size()) {
      cv::Mat neg;
      noise_bank_bgr_.convertTo(noise_pos_bgr_, CV_8U);  // saturates: the negative part becomes 0
      cv::subtract(cv::Scalar::all(0), noise_bank_bgr_, neg);
      neg.convertTo(noise_neg_bgr_, CV_8U);
    }
    cv::Size whole;
    cv::Point offset;
    window.locateROI(whole, offset);
    const cv::Rect at(offset, img.size());
    cv::add(img, noise_pos_bgr_(at), img);
    cv::subtract(img, noise_neg_bgr_(at), img);
  }
  return img;
}

cv::Mat Renderer::thermal(const geo::Camera& camera, const geo::CameraPose& pose, const Exposure* exposure) {
  const double scale = config_.thermal_detector_scale;
  if (!(scale > 0 && scale <= 1))
    throw InputError("render: thermal_detector_scale " + std::to_string(scale) + " is outside (0, 1]");
  const geo::CameraIntrinsics& k = camera.intrinsics();
  const int w = std::max(2, static_cast<int>(std::lround(k.width_px * scale)));
  const int h = std::max(2, static_cast<int>(std::lround(k.height_px * scale)));
  if (w == k.width_px && h == k.height_px) return thermal_at_detector(camera, pose, exposure, 1.0);
  // The detector as a camera of its own: the same lens and field of view on a coarser grid.
  const geo::Camera detector_camera = camera.resampled(w, h);
  const cv::Mat detector =
      thermal_at_detector(detector_camera, pose, exposure, static_cast<double>(k.width_px) / w);
  cv::Mat out;
  cv::resize(detector, out, cv::Size(k.width_px, k.height_px), 0, 0, cv::INTER_LINEAR);
  return out;
}

cv::Mat Renderer::thermal_at_detector(const geo::Camera& camera, const geo::CameraPose& pose, const Exposure* exposure,
                                      double frame_px_per_detector_px) {
  // The half-size temperature raster when no detector pixel sees less than 1.5 raster pixels: it
  // is then at most 1.33 detector pixels, and its 2 x 2 means model the detector's integration
  // over its footprint better than point samples of the fine raster do.
  Eigen::Matrix3d half_to_ortho;
  half_to_ortho << 2, 0, 0.5, 0, 2, 0.5, 0, 0, 1;
  cv::Mat t = finest_step_px(camera, pose) >= 1.5
                  ? sample(ortho_.temperature_half_c(), half_to_ortho, camera, pose, cv::BORDER_REPLICATE, {})
                  : sample(ortho_.temperature_c(), Eigen::Matrix3d::Identity(), camera, pose, cv::BORDER_REPLICATE, {});
  if (exposure) smear(t, camera, pose, *exposure);
  optics_blur(t, config_.optics_blur_px / frame_px_per_detector_px);
  const double halo_sigma_px = config_.halo_sigma_px / frame_px_per_detector_px;
  if (!config_.radiometric && config_.halo_gain > 0 && halo_sigma_px > 0) {
    // The wide blur at a quarter of the size: a halo is smooth, and full size costs ten times more.
    cv::Mat small, wide;
    cv::resize(t, small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
    cv::GaussianBlur(small, small, cv::Size(0, 0), halo_sigma_px / 4.0);
    cv::resize(small, wide, t.size(), 0, 0, cv::INTER_LINEAR);
    cv::addWeighted(t, 1.0 + config_.halo_gain, wide, -config_.halo_gain, 0.0, t);
  }
  if (config_.thermal_noise_sd_c > 0) t += noise(noise_bank_c_, CV_32F, config_.thermal_noise_sd_c, t.size());
  cv::Mat out;
  if (config_.radiometric) {
    t.convertTo(out, CV_16U, 100.0, 273.15 * 100.0);
    return out;
  }
  // Automatic gain like the ThermalEye: the frame's range, a small share clipped at each end.
  std::vector<float> s;
  s.reserve(static_cast<std::size_t>(t.total() / 16 + 1));
  for (int y = 0; y < t.rows; y += 4)
    for (int x = 0; x < t.cols; x += 4) s.push_back(t.at<float>(y, x));
  const std::size_t clip = static_cast<std::size_t>(config_.agc_clip_fraction * s.size());
  std::nth_element(s.begin(), s.begin() + clip, s.end());
  const double lo = s[clip];
  std::nth_element(s.begin(), s.end() - 1 - clip, s.end());
  const double hi = std::max(lo + 1.0, static_cast<double>(s[s.size() - 1 - clip]));
  t.convertTo(out, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  return out;
}

}  // namespace sar::sim
