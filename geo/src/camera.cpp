// Camera model: OpenCV does the distortion arithmetic and the calibration file format.
#include <sar/geo/camera.hpp>
#include <sar/geo/error.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include <yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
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

// An OpenCV calibration file read with libyaml. OpenCV 4.6's own YAML reader never returns on
// some malformed files (fuzz/regressions/camera_yaml) and allocates whatever a file states;
// libyaml is fuzzed upstream and builds a tree without expanding aliases, and a calibration is a
// handful of keys.
class CalibrationYaml {
 public:
  explicit CalibrationYaml(const std::filesystem::path& file) : name_(file.string()) {
    constexpr std::uintmax_t kMaxBytes = 1 << 20;
    std::error_code ec;
    const std::uintmax_t bytes = std::filesystem::file_size(file, ec);
    require(!ec, name_, "cannot read the calibration file");
    require(bytes <= kMaxBytes, name_, "a calibration file is a few hundred bytes; this one is " + std::to_string(bytes));
    std::ifstream in(file, std::ios::binary);
    require(in.good(), name_, "cannot read the calibration file");
    std::ostringstream text;
    text << in.rdbuf();
    text_ = text.str();
    // OpenCV writes "%YAML:1.0", which YAML itself does not define: blank it, keeping line numbers.
    if (text_.rfind("%YAML:", 0) == 0) text_.replace(0, text_.find('\n'), "");

    yaml_parser_t parser;
    require(yaml_parser_initialize(&parser) != 0, name_, "out of memory");
    std::unique_ptr<yaml_parser_t, void (*)(yaml_parser_t*)> parser_guard(&parser, yaml_parser_delete);
    yaml_parser_set_input_string(&parser, reinterpret_cast<const unsigned char*>(text_.data()), text_.size());
    if (!yaml_parser_load(&parser, doc_.get())) throw InputError(name_ + ": " + problem(parser));
    loaded_ = true;
    yaml_document_t second;
    if (!yaml_parser_load(&parser, &second)) throw InputError(name_ + ": " + problem(parser));
    const bool more = yaml_document_get_root_node(&second) != nullptr;
    yaml_document_delete(&second);
    require(!more, name_, "a second YAML document; a calibration is one");

    const yaml_node_t* root = yaml_document_get_root_node(doc_.get());
    require(root != nullptr && root->type == YAML_MAPPING_NODE, name_, "not a calibration: expected a mapping of keys");
    root_ = root;
  }
  CalibrationYaml(const CalibrationYaml&) = delete;
  CalibrationYaml& operator=(const CalibrationYaml&) = delete;

  int integer(const char* key) const {
    const long long v = whole(scalar(at(root_, key), key), key);
    require(v >= INT32_MIN && v <= INT32_MAX, name_, std::string("key '") + key + "' is out of range: " + std::to_string(v));
    return static_cast<int>(v);
  }

  // An opencv-matrix (rows, cols, dt, data) whose element count is one of `totals`.
  std::vector<double> matrix(const char* key, std::initializer_list<std::size_t> totals) const {
    const yaml_node_t* m = at(root_, key);
    require(m->type == YAML_MAPPING_NODE, name_, std::string("key '") + key + "' must be an opencv-matrix");
    const std::string field = std::string(key) + ".";
    const long long rows = whole(scalar(at(m, "rows", key), (field + "rows").c_str()), (field + "rows").c_str());
    const long long cols = whole(scalar(at(m, "cols", key), (field + "cols").c_str()), (field + "cols").c_str());
    const yaml_node_t* data = at(m, "data", key);
    require(data->type == YAML_SEQUENCE_NODE, name_, "key '" + field + "data' must be a list of numbers");
    std::vector<double> values;
    for (const yaml_node_item_t* i = data->data.sequence.items.start; i < data->data.sequence.items.top; ++i)
      values.push_back(number(scalar(node(*i), (field + "data").c_str()), (field + "data").c_str()));
    require(rows >= 1 && cols >= 1 && static_cast<std::size_t>(rows * cols) == values.size(), name_,
            "key '" + field + "data' holds " + std::to_string(values.size()) + " values for " + std::to_string(rows) +
                " rows and " + std::to_string(cols) + " cols");
    std::string allowed;
    for (std::size_t t : totals) {
      if (values.size() == t) return values;
      allowed += (allowed.empty() ? "" : " or ") + std::to_string(t);
    }
    throw InputError(name_ + ": key '" + key + "' must hold " + allowed + " values, got " + std::to_string(values.size()) +
                     (std::string(key) == "distortion_coefficients" ? " (k1, k2, p1, p2[, k3])" : " (a 3x3 matrix)"));
  }

 private:
  static std::string problem(const yaml_parser_t& p) {
    return "line " + std::to_string(p.problem_mark.line + 1) + ": not a readable calibration file (" +
           (p.problem ? p.problem : "YAML error") + (p.context ? std::string(", ") + p.context : std::string()) + ")";
  }

  const yaml_node_t* node(int id) const {
    const yaml_node_t* n = yaml_document_get_node(doc_.get(), id);
    require(n != nullptr, name_, "a broken YAML tree");
    return n;
  }

  // The value of `key` in mapping `m`; a key given twice is ambiguous.
  const yaml_node_t* at(const yaml_node_t* m, const char* key, const char* parent = nullptr) const {
    const std::string path = parent ? std::string(parent) + "." + key : std::string(key);
    const yaml_node_t* found = nullptr;
    for (const yaml_node_pair_t* p = m->data.mapping.pairs.start; p < m->data.mapping.pairs.top; ++p) {
      const yaml_node_t* k = node(p->key);
      if (k->type != YAML_SCALAR_NODE || view(k) != key) continue;
      require(found == nullptr, name_, "key '" + path + "' is given twice");
      found = node(p->value);
    }
    require(found != nullptr, name_, "missing key '" + path + "'");
    return found;
  }

  static std::string_view view(const yaml_node_t* n) {
    return {reinterpret_cast<const char*>(n->data.scalar.value), n->data.scalar.length};
  }

  std::string_view scalar(const yaml_node_t* n, const char* key) const {
    require(n->type == YAML_SCALAR_NODE, name_, std::string("key '") + key + "' must be a number");
    return view(n);
  }

  long long whole(std::string_view s, const char* key) const {
    long long v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    require(ec == std::errc() && end == s.data() + s.size(), name_,
            std::string("key '") + key + "' must be an integer, got '" + std::string(s.substr(0, 40)) + "'");
    return v;
  }

  // A YAML float, .nan and .inf included: the camera model names the field that is not finite.
  double number(std::string_view s, const char* key) const {
    std::string lower(s.substr(0, 8));
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    if (s.size() <= 5 && lower == ".nan") return NAN;
    if (s.size() <= 5 && (lower == ".inf" || lower == "+.inf")) return INFINITY;
    if (s.size() <= 5 && lower == "-.inf") return -INFINITY;
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    double v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    require(ec == std::errc() && end == s.data() + s.size(), name_,
            std::string("key '") + key + "' must hold numbers, got '" + std::string(s.substr(0, 40)) + "'");
    return v;
  }

  // Frees the tree however the constructor leaves, once libyaml has built it.
  struct Document {
    bool* loaded;
    void operator()(yaml_document_t* d) const {
      if (*loaded) yaml_document_delete(d);
      delete d;
    }
  };

  std::string name_;
  std::string text_;
  bool loaded_ = false;
  std::unique_ptr<yaml_document_t, Document> doc_{new yaml_document_t{}, Document{&loaded_}};
  const yaml_node_t* root_ = nullptr;
};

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
  constexpr int kMaxSide_px = 65536;  // no camera's image is wider
  require(k.width_px <= kMaxSide_px, "camera.image_width",
          "at most " + std::to_string(kMaxSide_px) + " px, got " + std::to_string(k.width_px));
  require(k.height_px <= kMaxSide_px, "camera.image_height",
          "at most " + std::to_string(kMaxSide_px) + " px, got " + std::to_string(k.height_px));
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
  // A pinhole's view ends short of 180 deg: a corner 85 deg off the axis (tan 85 = 11.4 focal
  // lengths) is a focal length in other units, not a lens (a fisheye needs another model).
  constexpr double kMaxCornerRadius = 11.43;
  require(corner < kMaxCornerRadius, "camera.camera_matrix.fx",
          "the image's corner lies " + std::to_string(corner) +
              " focal lengths off the axis, more than 85 deg: no pinhole lens sees that wide; is the focal "
              "length in pixels?");
  const double r = fold_radius_;
  const double reach = std::isfinite(r) ? r * (1 + k1 * r * r + k2 * std::pow(r, 4) + k3 * std::pow(r, 6)) : INFINITY;
  require(reach > corner, "camera.distortion_coefficients",
          "the radial distortion turns back at " + std::to_string(r) + " (normalised radius), inside the image (corner " +
              std::to_string(corner) + "): no real lens does; is the calibration for this camera?");
  // OpenCV inverts the distortion by fixed-point iteration, which converges for a real lens but
  // not for a strong one (k1 = 100 put pixel (0, 0) 18 m from where it looks, 5 m): every pixel
  // of a grid over the image must come back to itself, or the calibration is refused.
  if (!has_distortion()) return;
  constexpr int kGrid = 9;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const Eigen::Vector2d pixel(-0.5 + k.width_px * i / (kGrid - 1.0),
                                  -0.5 + k.height_px * j / (kGrid - 1.0));
      const double off_px = (distort_from_normalized(undistort_to_normalized(pixel)) - pixel).norm();
      require(off_px < 0.01, "camera.distortion_coefficients",
              "too strong to invert: pixel (" + std::to_string(pixel.x()) + ", " + std::to_string(pixel.y()) +
                  ") comes back " + std::to_string(off_px) + " px away; is the calibration for this camera?");
    }
}

Camera Camera::resampled(int width_px, int height_px) const {
  require(width_px > 0, "camera.image_width", "must be positive, got " + std::to_string(width_px));
  require(height_px > 0, "camera.image_height", "must be positive, got " + std::to_string(height_px));
  const double sx = static_cast<double>(width_px) / k_.width_px,
               sy = static_cast<double>(height_px) / k_.height_px;
  Camera out = *this;
  out.k_.width_px = width_px;
  out.k_.height_px = height_px;
  out.k_.fx_px = k_.fx_px * sx;
  out.k_.fy_px = k_.fy_px * sy;
  out.k_.cx_px = (k_.cx_px + 0.5) * sx - 0.5;
  out.k_.cy_px = (k_.cy_px + 0.5) * sy - 0.5;
  return out;
}

Camera Camera::load_yaml(const std::filesystem::path& file) {
  const std::string name = file.string();
  const CalibrationYaml doc(file);
  CameraIntrinsics k;
  k.width_px = doc.integer("image_width");
  k.height_px = doc.integer("image_height");
  const std::vector<double> km = doc.matrix("camera_matrix", {9});
  k.fx_px = km[0];
  k.fy_px = km[4];
  k.cx_px = km[2];
  k.cy_px = km[5];
  const std::vector<double> dm = doc.matrix("distortion_coefficients", {4, 5});
  std::copy(dm.begin(), dm.end(), k.distortion.begin());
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
