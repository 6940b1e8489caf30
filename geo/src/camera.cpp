// Camera model: OpenCV does the distortion arithmetic and the calibration file format.
#include <sar/geo/camera.hpp>
#include <sar/geo/error.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace sar::geo {
namespace {

void require(bool ok, const std::string& where, const std::string& why) {
  if (!ok) throw InputError(where + ": " + why);
}

cv::Matx33d camera_matrix(const CameraIntrinsics& k) {
  return {k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0};
}

cv::Matx<double, 1, 5> distortion_row(const CameraIntrinsics& k) {
  return {k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]};
}

}  // namespace

CameraIntrinsics CameraIntrinsics::from_hfov(int width_px, int height_px, double hfov_rad) {
  CameraIntrinsics k;
  k.width_px = width_px;
  k.height_px = height_px;
  k.fx_px = k.fy_px = 0.5 * width_px / std::tan(0.5 * hfov_rad);
  k.cx_px = 0.5 * (width_px - 1);
  k.cy_px = 0.5 * (height_px - 1);
  return k;
}

Camera::Camera(const CameraIntrinsics& k) : k_(k) {
  require(k.width_px > 0, "camera.image_width", "must be positive, got " + std::to_string(k.width_px));
  require(k.height_px > 0, "camera.image_height", "must be positive, got " + std::to_string(k.height_px));
  require(std::isfinite(k.fx_px) && k.fx_px > 0, "camera.camera_matrix.fx", "focal length must be positive");
  require(std::isfinite(k.fy_px) && k.fy_px > 0, "camera.camera_matrix.fy", "focal length must be positive");
  require(std::isfinite(k.cx_px), "camera.camera_matrix.cx", "not a finite number");
  require(std::isfinite(k.cy_px), "camera.camera_matrix.cy", "not a finite number");
  for (std::size_t i = 0; i < k.distortion.size(); ++i)
    require(std::isfinite(k.distortion[i]), "camera.distortion_coefficients[" + std::to_string(i) + "]",
            "not a finite number");
  // Brown's radial polynomial r (1 + k1 r^2 + k2 r^4 + k3 r^6) turns back at some radius: beyond
  // it two directions meet one pixel and projecting is ambiguous. A real lens is monotone over
  // its image; a calibration that folds inside the image is wrong (or for another camera).
  const double k1 = k.distortion[0], k2 = k.distortion[1], k3 = k.distortion[4];
  auto slope = [&](double r) {
    const double u = r * r;
    return 1 + 3 * k1 * u + 5 * k2 * u * u + 7 * k3 * u * u * u;
  };
  for (double r = 0.0; r < 20.0; r += 0.001)
    if (slope(r) <= 0) {
      fold_radius_ = r;
      break;
    }
  const double corner = std::max({std::hypot(k.cx_px + 0.5, k.cy_px + 0.5) , std::hypot(k.width_px - 0.5 - k.cx_px, k.cy_px + 0.5),
                                  std::hypot(k.cx_px + 0.5, k.height_px - 0.5 - k.cy_px),
                                  std::hypot(k.width_px - 0.5 - k.cx_px, k.height_px - 0.5 - k.cy_px)}) /
                        std::min(k.fx_px, k.fy_px);
  const double r = fold_radius_;
  const double reach = std::isfinite(r) ? r * (1 + k1 * r * r + k2 * std::pow(r, 4) + k3 * std::pow(r, 6)) : INFINITY;
  require(reach > corner, "camera.distortion_coefficients",
          "the radial distortion turns back at " + std::to_string(r) + " (normalised radius), inside the image (corner " +
              std::to_string(corner) + "): no real lens does; is the calibration for this camera?");
}

Camera Camera::load_yaml(const std::filesystem::path& file) {
  const std::string name = file.string();
  // OpenCV 4.6's YAML reader never returns on some malformed files (a second document whose
  // marker carries a directive, "---%YAML:1.0", then a "-#" line: fuzz/regressions/camera_yaml).
  // A calibration is one small document: refuse anything else before OpenCV reads it.
  {
    constexpr std::uintmax_t kMaxBytes = 1 << 20;
    std::error_code ec;
    const std::uintmax_t bytes = std::filesystem::file_size(file, ec);
    require(!ec, name, "cannot read the calibration file");
    require(bytes <= kMaxBytes, name, "a calibration file is a few hundred bytes; this one is " + std::to_string(bytes));
    std::ifstream in(file, std::ios::binary);
    std::string line;
    int documents = 0;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.rfind("---", 0) == 0) ++documents;
      require(documents <= 1, name, "line " + std::to_string(n) + ": a second YAML document; a calibration is one");
      require(n == 1 || line.find("%YAML") == std::string::npos, name,
              "line " + std::to_string(n) + ": a %YAML directive after the first line");
    }
  }
  cv::FileStorage fs;
  try {
    fs.open(name, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(name + ": not a readable OpenCV calibration file (" + e.msg + ")");
  } catch (const std::exception& e) {  // the parser's own allocations fail too (std::length_error)
    throw InputError(name + ": not a readable OpenCV calibration file (" + e.what() + ")");
  }
  require(fs.isOpened(), name, "cannot open the calibration file");

  auto node = [&](const char* key) {
    cv::FileNode n;
    try {
      n = fs[key];  // a mangled file's tree throws here, not at open
    } catch (const cv::Exception& e) {
      throw InputError(name + ": not a readable OpenCV calibration file (" + e.msg + ")");
    } catch (const std::exception& e) {
      throw InputError(name + ": not a readable OpenCV calibration file (" + e.what() + ")");
    }
    require(!n.empty() && !n.isNone(), name, std::string("missing key '") + key + "'");
    return n;
  };
  auto matrix = [&](const char* key) {
    cv::Mat m;
    try {
      // Its size first: a stated 10^9 rows would be allocated before anything is read.
      const cv::FileNode n = node(key);
      const cv::FileNode rows = n["rows"], cols = n["cols"];
      require(rows.isInt() && cols.isInt() && static_cast<int>(rows) >= 1 && static_cast<int>(rows) <= 16 &&
                  static_cast<int>(cols) >= 1 && static_cast<int>(cols) <= 16,
              name, std::string("key '") + key + "' must be a small opencv-matrix (rows and cols 1..16)");
      n >> m;
    } catch (const cv::Exception& e) {
      throw InputError(name + ": key '" + key + "' is not an OpenCV matrix (" + e.msg + ")");
    }
    require(!m.empty(), name, std::string("key '") + key + "' is empty");
    m.convertTo(m, CV_64F);
    return m;
  };
  auto integer = [&](const char* key) {
    cv::FileNode n = node(key);
    require(n.isInt(), name, std::string("key '") + key + "' must be an integer");
    try {
      return static_cast<int>(n);
    } catch (const cv::Exception& e) {
      throw InputError(name + ": key '" + key + "' is not a readable integer (" + e.msg + ")");
    }
  };

  CameraIntrinsics k;
  k.width_px = integer("image_width");
  k.height_px = integer("image_height");
  const cv::Mat km = matrix("camera_matrix");
  require(km.rows == 3 && km.cols == 3, name, "key 'camera_matrix' must be 3x3");
  k.fx_px = km.at<double>(0, 0);
  k.fy_px = km.at<double>(1, 1);
  k.cx_px = km.at<double>(0, 2);
  k.cy_px = km.at<double>(1, 2);
  const cv::Mat dm = matrix("distortion_coefficients");
  require(dm.total() == 4 || dm.total() == 5, name,
          "key 'distortion_coefficients' must hold 4 or 5 values (k1, k2, p1, p2[, k3]), got " +
              std::to_string(dm.total()));
  for (std::size_t i = 0; i < dm.total(); ++i) k.distortion[i] = dm.at<double>(static_cast<int>(i));
  try {
    return Camera(k);
  } catch (const InputError& e) {
    throw InputError(name + ": " + e.what());
  }
}

void Camera::save_yaml(const std::filesystem::path& file) const {
  cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError(file.string() + ": cannot write the calibration file");
  fs << "image_width" << k_.width_px << "image_height" << k_.height_px;
  fs << "camera_matrix" << cv::Mat(camera_matrix(k_));
  fs << "distortion_coefficients" << cv::Mat(distortion_row(k_));
}

bool Camera::has_distortion() const {
  for (double d : k_.distortion)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d Camera::undistort_to_normalized(const Eigen::Vector2d& pixel) const {
  if (!has_distortion()) return {(pixel.x() - k_.cx_px) / k_.fx_px, (pixel.y() - k_.cy_px) / k_.fy_px};
  const std::vector<cv::Point2d> in{{pixel.x(), pixel.y()}};
  std::vector<cv::Point2d> out;
  // OpenCV's default stops after 5 fixed-point iterations (~1e-2 px at wide-angle corners); ask for
  // convergence so that pixel -> ray -> pixel closes to 1e-6 px.
  cv::undistortPoints(in, out, camera_matrix(k_), distortion_row(k_), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-13));
  return {out[0].x, out[0].y};
}

Eigen::Vector2d Camera::distort_from_normalized(const Eigen::Vector2d& n) const {
  if (!has_distortion()) return {n.x() * k_.fx_px + k_.cx_px, n.y() * k_.fy_px + k_.cy_px};
  const std::vector<cv::Point3d> in{{n.x(), n.y(), 1.0}};
  std::vector<cv::Point2d> out;
  const cv::Vec3d zero(0, 0, 0);
  cv::projectPoints(in, zero, zero, camera_matrix(k_), distortion_row(k_), out);
  return {out[0].x, out[0].y};
}

Eigen::Vector3d Camera::ray_optical(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = undistort_to_normalized(pixel);
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

std::optional<Eigen::Vector2d> Camera::project_optical(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0.0) || !p.allFinite()) return std::nullopt;
  // Beyond the fold of the distortion the pixel would be that of another direction.
  if (std::hypot(p.x() / p.z(), p.y() / p.z()) >= fold_radius_) return std::nullopt;
  return distort_from_normalized({p.x() / p.z(), p.y() / p.z()});
}

bool Camera::in_image(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() <= k_.width_px - 0.5 &&
         pixel.y() <= k_.height_px - 0.5;
}

}  // namespace sar::geo
