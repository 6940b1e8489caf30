// Rendering the world for the cameras: the ground painted once on a north-up orthomosaic (colour
// and apparent temperature, <= 5 cm/px), then each frame sampled through the camera's true pose
// and calibration (a homography on flat ground; a per-pixel map when the lens distorts; on a
// terrain grid, rays cast through a lattice of pixels and interpolated between them).
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <random>

#include "sar/geo/camera.hpp"
#include "sar/geo/rotation.hpp"
#include "sar/sim/pedestrians.hpp"
#include "sar/sim/world.hpp"

namespace sar::sim {

struct OrthoConfig {
  double resolution_m = 0.05;  ///< ground size of one raster pixel (finest: a large world is painted coarser)
  double margin_m = 60.0;       ///< painted beyond the cover, bodies and distractors
  /// Most raster pixels: about 19 bytes each while painted, so 100 Mpx is about 2 GB (a 0.5 km
  /// square at 5 cm); a larger world is painted coarser than resolution_m (up to 0.12 m).
  double pixel_budget = 100e6;
  double body_length_m = 1.75;  ///< a person's (and a dummy's) length on the ground
};

/// The painted ground. Bodies use real walkers (vtest.avi crops with their masks) lying at their
/// heading; the thermal silhouette is the same mask at the body's temperature.
class Orthomosaic {
 public:
  /// Throws sar::InputError when there are bodies but no crops.
  Orthomosaic(const World& world, const std::vector<PedestrianCrop>& crops, OrthoConfig config = {});
  /// The ground and the distractors only; paint_bodies() adds the bodies (so the walkers can be
  /// found while the ground is painted), before any Renderer samples it: renderers keep copies of
  /// the part in view.
  explicit Orthomosaic(const World& world, OrthoConfig config = {});
  void paint_bodies(const World& world, const std::vector<PedestrianCrop>& crops);

  [[nodiscard]] const cv::Mat& colour() const { return colour_; }              ///< CV_8UC4 (BGR + unused)
  [[nodiscard]] const cv::Mat& temperature_c() const { return temperature_; }  ///< CV_32FC1
  /// The temperature at twice the pixel size, each pixel the mean of 2 x 2: what a thermal detector
  /// whose pixels see more ground than two raster pixels integrates (and a quarter of the memory
  /// to read per frame). Its pixel (c, r) is the raster's (2c + 0.5, 2r + 0.5).
  [[nodiscard]] const cv::Mat& temperature_half_c() const { return temperature_half_; }
  /// Raster coordinates (column, row) of a local point: north up, pixel centres at integers.
  [[nodiscard]] Eigen::Vector2d to_raster(double north_m, double east_m) const;
  /// 3x3 matrix taking raster (column, row, 1) to local (north, east, 1).
  [[nodiscard]] Eigen::Matrix3d raster_to_local() const;
  [[nodiscard]] double resolution_m() const { return config_.resolution_m; }

  /// A body's walker at its own resolution, for drawing it sharp in the colour frames: the raster
  /// keeps every body too, but at a few centimetres per pixel a 1.75 m walker there has too little
  /// detail for the cascades at low altitude.
  struct BodySprite {
    cv::Mat bgr, mask;
    Eigen::Matrix3d crop_to_local;  ///< crop (column, row, 1) -> local (north, east, 1)
    Eigen::Vector2d position_ne_m;
    double radius_m = 1.0;
  };
  [[nodiscard]] const std::vector<BodySprite>& body_sprites() const { return sprites_; }

 private:
  OrthoConfig config_;
  std::vector<BodySprite> sprites_;
  double north0_m_ = 0, east0_m_ = 0;  // local position of raster pixel (0, 0)
  cv::Mat colour_, temperature_, temperature_half_;
  void halve_temperature();
};

struct RenderConfig {
  double colour_noise_sd = 3.0;      ///< sensor noise, grey levels
  double thermal_noise_sd_c = 0.12;  ///< NETD-like noise, degrees C
  double optics_blur_px = 0.7;       ///< Gaussian sigma of the optics, both cameras
  bool radiometric = false;          ///< thermal as 16-bit counts (T = counts x 0.01 - 273.15)
  /// Automatic gain: share of pixels clipped at each end. 0.02 % is fewer pixels than a body at
  /// 50 m, so a lone body on grass sets the top of the range instead of saturating together with
  /// the warmest grass (at 0.5 % its contrast fell below the relative threshold).
  double agc_clip_fraction = 0.0002;
  /// Thermal halo of the camera's edge enhancement: T + gain x (T - T blurred over halo_sigma_px),
  /// a bright rim inside and a dark ring around every hot object (8-bit output only: radiometric
  /// streams carry no edge enhancement). 0 here turns it off; realistic_profile() below turns it on.
  double halo_gain = 0.0;
  double halo_sigma_px = 6.0;
  /// The thermal detector's pixel grid against the frame's: an uncooled microbolometer has far
  /// fewer pixels than the PAL video it outputs (384 x 288 behind a 768 x 576 stream at 0.5), so
  /// the scene is sampled, blurred, noised and gained at the detector's resolution and the 8-bit
  /// (or 16-bit) result resampled to the frame (bilinear, pixel centres aligned). 1 samples every
  /// frame pixel. Optics blur and halo widths stay in frame pixels.
  double thermal_detector_scale = 0.5;
};

/// What a camera's frames carry that the clean defaults above do not: the edge-enhancement halo, a
/// microbolometer's time constant and a 1/250 s shutter. The simulated platform renders with it
/// unless its `render.profile` is clean (docs/plugins.md); `sar bench detect` renders its scenes
/// with it.
struct RenderProfile {
  RenderConfig render;
  double thermal_smear_s = 0.0;    ///< thermal exposure (the detector's time constant)
  double colour_exposure_s = 0.0;  ///< colour shutter time
};
[[nodiscard]] RenderProfile realistic_profile();

/// Where the camera was when an exposure began: the image smears along the motion of the view
/// between that pose and the frame's (thermal: the microbolometer's time constant, colour: the
/// shutter time).
struct Exposure {
  geo::CameraPose start;  ///< the true camera pose at the start of the exposure
};

/// Renders frames; one instance per thread (it keeps scratch maps and an RNG).
class Renderer {
 public:
  Renderer(const Orthomosaic& ortho, const World& world, RenderConfig config = {}, std::uint32_t seed = 1);

  /// The colour image (CV_8UC3) of a camera at its true pose.
  [[nodiscard]] cv::Mat colour(const geo::Camera& camera, const geo::CameraPose& pose,
                               const Exposure* exposure = nullptr);
  /// The thermal image: CV_8UC1 with automatic gain, or CV_16UC1 radiometric counts.
  [[nodiscard]] cv::Mat thermal(const geo::Camera& camera, const geo::CameraPose& pose,
                                const Exposure* exposure = nullptr);

 private:
  cv::Mat thermal_at_detector(const geo::Camera& detector, const geo::CameraPose& pose, const Exposure* exposure,
                              double frame_px_per_detector_px);
  // Sampling a raster whose (column, row, 1) `to_ortho` takes to the orthomosaic's. With
  // `ground_blurred`, the optics blur of `blur_sigma_px` image pixels may be applied to the raster
  // instead of the frame (where the view is a similarity); *ground_blurred says whether it was.
  cv::Mat sample(const cv::Mat& raster, const Eigen::Matrix3d& to_ortho, const geo::Camera& camera,
                 const geo::CameraPose& pose, int border_type, const cv::Scalar& border, double blur_sigma_px = 0,
                 bool* ground_blurred = nullptr);
  cv::Mat sample_terrain(const cv::Mat& raster, const Eigen::Matrix3d& to_ortho, const geo::Camera& camera,
                         const geo::CameraPose& pose, int border_type, const cv::Scalar& border);
  // The smallest ground distance between neighbouring pixels, in orthomosaic pixels (infinity
  // when no corner of the view sees the ground).
  [[nodiscard]] double finest_step_px(const geo::Camera& camera, const geo::CameraPose& pose) const;
  [[nodiscard]] double ground_down_at(const Eigen::Vector2d& ne_m) const;
  cv::Mat noise(cv::Mat& bank, int type, double sd, cv::Size size);  // a window of a noise bank
  // Draws the bodies; `blur_sigma_px` > 0 blurs each one and the pixels around it.
  void draw_bodies(cv::Mat& img, const geo::Camera& camera, const geo::CameraPose& pose, double blur_sigma_px) const;
  void smear(cv::Mat& img, const geo::Camera& camera, const geo::CameraPose& pose, const Exposure& exposure) const;
  const Orthomosaic& ortho_;
  double ground_down_m_;
  std::optional<geo::TerrainGrid> terrain_;
  RenderConfig config_;
  std::mt19937 rng_;
  // The part of a raster in view, copied with a margin and kept while later views stay inside it
  // (consecutive frames of a flight overlap almost wholly). It is stored transposed when the
  // image's rows run along the raster's columns: cv::remap then walks memory along rows, and a
  // view flying east or west sampled a tenth to a half slower than one flying north.
  struct Window {
    const void* raster = nullptr;  // the raster's pixels (the orthomosaic's never change)
    bool transposed = false;
    double blur_sigma_px = 0;  // the optics blur applied to the copy, in raster pixels
    cv::Rect roi;              // where the copy lies in the raster
    cv::Mat pixels;
    std::uint64_t used = 0;  // when it was last sampled, to replace the longest unused
  };
  struct WindowView {
    cv::Mat pixels;
    Eigen::Matrix3d to_raster;  // window (col, row, 1) -> raster (col, row, 1)
    bool blurred = false;
  };
  /// The pixels of `raster` inside `needed`, from a kept copy when one covers it; the raster itself
  /// (never blurred) when `needed` is all of it. `transpose` when image rows run along raster
  /// columns; `blur_sigma_px` > 0 blurs the copy by that much.
  WindowView window(const cv::Mat& raster, const cv::Rect& needed, bool transpose, double blur_sigma_px);
  std::array<Window, 3> windows_;  // colour, temperature and its half-size raster
  std::uint64_t windows_used_ = 0;
  cv::Mat lattice_, lattice_map_;          // raster position every few pixels, and per pixel
  void optics_blur(cv::Mat& img, double sigma_px) const;
  cv::Mat noise_bank_c_, noise_bank_bgr_;  // precomputed noise, sampled at a random offset
  cv::Mat noise_pos_bgr_, noise_neg_bgr_;  // the colour bank's positive and negative parts, 8-bit
  struct Undistorted {  // per distorting camera: each pixel's undistorted normalised coordinates
    geo::CameraIntrinsics k;
    cv::Mat xy;  // CV_32FC2
  };
  std::vector<Undistorted> undistorted_;
};

}  // namespace sar::sim
