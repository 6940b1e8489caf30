// Pinhole camera with Brown-Conrady distortion (k1, k2, p1, p2, k3), as OpenCV models it, read
// from and written to OpenCV's calibration YAML. Pixel coordinates: OpenCV's, (0, 0) is the centre
// of the top-left pixel, u to the right, v down.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <filesystem>
#include <optional>

namespace sar::geo {

/// Intrinsic calibration of one camera.
struct CameraIntrinsics {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;  ///< focal length along u, pixels
  double fy_px = 0.0;  ///< focal length along v, pixels
  double cx_px = 0.0;  ///< principal point u, pixels
  double cy_px = 0.0;  ///< principal point v, pixels
  std::array<double, 5> distortion{};  ///< OpenCV order: k1, k2, p1, p2, k3

  /// A distortion-free camera of the given size and horizontal field of view, principal point at
  /// the image centre and square pixels.
  [[nodiscard]] static CameraIntrinsics from_hfov(int width_px, int height_px, double hfov_rad);
};

/// A validated camera model. Immutable; cheap to copy; thread-safe.
class Camera {
 public:
  /// Validates: positive size, positive finite focal lengths, finite principal point and
  /// distortion, and a radial distortion that does not turn back inside the image
  /// (sar::InputError naming the field).
  explicit Camera(const CameraIntrinsics& intrinsics);

  /// Reads OpenCV calibration YAML (keys image_width, image_height, camera_matrix,
  /// distortion_coefficients). sar::InputError names the file and the key.
  [[nodiscard]] static Camera load_yaml(const std::filesystem::path& file);
  /// Writes the same keys; load_yaml(save_yaml(c)) == c.
  void save_yaml(const std::filesystem::path& file) const;

  [[nodiscard]] const CameraIntrinsics& intrinsics() const { return k_; }
  [[nodiscard]] int width_px() const { return k_.width_px; }
  [[nodiscard]] int height_px() const { return k_.height_px; }
  [[nodiscard]] bool has_distortion() const;

  /// @return the same lens on a grid of another size over the same field of view, its pixel
  /// centres where cv::resize puts them (u = (u' + 0.5) width / width' - 0.5). The distortion
  /// checks this camera passed hold for it, and are not made again (a renderer resamples per frame).
  [[nodiscard]] Camera resampled(int width_px, int height_px) const;

  /// @return the undistorted normalised image point (x/z, y/z) of a distorted pixel (OpenCV's
  /// iterative undistortion, refined to 1e-12 px).
  [[nodiscard]] Eigen::Vector2d undistort_to_normalized(const Eigen::Vector2d& pixel) const;
  /// @return the distorted pixel of an undistorted normalised image point.
  [[nodiscard]] Eigen::Vector2d distort_from_normalized(const Eigen::Vector2d& normalized) const;

  /// @return the unit viewing ray of a pixel in the OpenCV optical frame (z forward).
  [[nodiscard]] Eigen::Vector3d ray_optical(const Eigen::Vector2d& pixel) const;
  /// @return the pixel of a point in the optical frame, or nothing when it is behind the camera or
  /// beyond the radius where the lens's radial distortion turns back.
  [[nodiscard]] std::optional<Eigen::Vector2d> project_optical(const Eigen::Vector3d& point_optical) const;

  /// @return whether a pixel lies inside the image (pixel centres from 0 to size - 1, +/- 0.5).
  [[nodiscard]] bool in_image(const Eigen::Vector2d& pixel) const;

 private:
  CameraIntrinsics k_;
  double fold_radius_ = INFINITY;  ///< normalised radius where the radial distortion turns back
};

}  // namespace sar::geo
