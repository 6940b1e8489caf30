#include <sar/geo/camera.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/rotation.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <tuple>
#include <vector>

namespace sar::geo {
namespace {

// Every input the fuzzer found a crash with (fuzz/regressions/camera_yaml) is a clear refusal
// naming the file.
TEST(CameraFile, FuzzerFindingsAreRefusedNamingTheFile) {
  const std::filesystem::path dir = std::filesystem::path(SAR_SOURCE_DIR) / "fuzz/regressions/camera_yaml";
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    ++files;
    try {
      (void)Camera::load_yaml(entry.path());
      ADD_FAILURE() << entry.path() << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(entry.path().string()), std::string::npos) << e.what();
    }
  }
  EXPECT_GE(files, 1);
}

CameraIntrinsics wide_angle() {
  // Strong barrel distortion, like the DJI FC6310R of the orthority frames.
  CameraIntrinsics k;
  k.width_px = 1368;
  k.height_px = 912;
  k.fx_px = 911.7;
  k.fy_px = 910.2;
  k.cx_px = 681.4;
  k.cy_px = 462.0;
  k.distortion = {-0.264, 0.102, 0.00073, 0.00026, -0.0258};
  return k;
}

std::string expect_input_error(const std::filesystem::path& file) {
  try {
    (void)Camera::load_yaml(file);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << file;
  return {};
}

void write(const std::filesystem::path& file, const std::string& text) { std::ofstream(file) << text; }

const char* kMatrix =
    "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ FX, 0., 384., 0., 500., 288., 0., "
    "0., 1. ]\n";
const char* kDistortion =
    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n";

std::string yaml(const std::string& fx, bool width = true, bool matrix = true, bool distortion = true) {
  std::string s = "%YAML:1.0\n---\n";
  if (width) s += "image_width: 768\n";
  s += "image_height: 576\n";
  if (matrix) {
    std::string m = kMatrix;
    m.replace(m.find("FX"), 2, fx);
    s += m;
  }
  if (distortion) s += kDistortion;
  return s;
}

TEST(CameraYaml, SaveThenLoadGivesTheSameCamera) {
  const auto dir = sar::test::scratch_dir("camera-yaml");
  const Camera camera(wide_angle());
  camera.save_yaml(dir / "cam.yaml");
  const Camera loaded = Camera::load_yaml(dir / "cam.yaml");
  const auto& a = camera.intrinsics();
  const auto& b = loaded.intrinsics();
  EXPECT_EQ(a.width_px, b.width_px);
  EXPECT_EQ(a.height_px, b.height_px);
  EXPECT_DOUBLE_EQ(a.fx_px, b.fx_px);
  EXPECT_DOUBLE_EQ(a.fy_px, b.fy_px);
  EXPECT_DOUBLE_EQ(a.cx_px, b.cx_px);
  EXPECT_DOUBLE_EQ(a.cy_px, b.cy_px);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(a.distortion[i], b.distortion[i]);
}

TEST(CameraYaml, ProjectCameraFilesLoad) {
  const Camera dji = Camera::load_yaml(std::filesystem::path(SAR_SOURCE_DIR) / "data/cameras/dji-fc6310r-1368.yaml");
  EXPECT_EQ(dji.width_px(), 1368);
  EXPECT_NEAR(dji.intrinsics().fx_px, 0.6664614123723713 * 1368, 1e-6);
}

TEST(CameraYaml, MissingKeyIsNamedWithTheFile) {
  const auto dir = sar::test::scratch_dir("camera-missing");
  write(dir / "no-width.yaml", yaml("500.", false));
  write(dir / "no-matrix.yaml", yaml("500.", true, false));
  write(dir / "no-distortion.yaml", yaml("500.", true, true, false));
  for (const auto& [file, key] : {std::pair{"no-width.yaml", "image_width"}, std::pair{"no-matrix.yaml", "camera_matrix"},
                                  std::pair{"no-distortion.yaml", "distortion_coefficients"}}) {
    const std::string message = expect_input_error(dir / file);
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find(key), std::string::npos) << message;
  }
}

// Each refusal names the key, and a file that reads two ways is refused rather than read one way.
TEST(CameraYaml, AmbiguousOrOutOfRangeValuesAreRefusedNamingTheKey) {
  const auto dir = sar::test::scratch_dir("camera-values");
  const std::string good = yaml("500.");
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::vector<std::tuple<std::string, std::string, std::string>> cases{
      {"twice.yaml", good + "image_width: 640\n", "'image_width' is given twice"},
      {"huge-width.yaml", with("image_width: 768", "image_width: 3000000000"), "'image_width' is out of range"},
      {"float-width.yaml", with("image_width: 768", "image_width: 768.5"), "'image_width' must be an integer"},
      {"text-in-data.yaml", with("0., 384.", "zero, 384."), "'camera_matrix.data' must hold numbers"},
      {"short-data.yaml", with("0., 0., 1. ]", "0., 1. ]"), "'camera_matrix.data' holds 8 values for 3 rows"},
      {"wrong-size.yaml", with("cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]", "cols: 3\n   dt: d\n   data: [ 0., 0., 0. ]"),
       "'distortion_coefficients' must hold 4 or 5 values"},
      {"two-documents.yaml", good + "---\nimage_width: 1\n", "a second YAML document"},
      {"not-yaml.yaml", "image_width: [768\n", "line "},
      {"a-list.yaml", "- 1\n- 2\n", "expected a mapping"}};
  for (const auto& [file, text, reason] : cases) {
    write(dir / file, text);
    const std::string message = expect_input_error(dir / file);
    EXPECT_NE(message.find((dir / file).string()), std::string::npos) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << file << ": " << message;
  }
  // The standard YAML header reads as well as OpenCV's own.
  write(dir / "yaml-1.1.yaml", with("%YAML:1.0", "%YAML 1.1"));
  EXPECT_EQ(Camera::load_yaml(dir / "yaml-1.1.yaml").width_px(), 768);
}

TEST(CameraYaml, NonPositiveFocalLengthIsRejected) {
  const auto dir = sar::test::scratch_dir("camera-focal");
  write(dir / "zero.yaml", yaml("0."));
  write(dir / "negative.yaml", yaml("-500."));
  for (const char* file : {"zero.yaml", "negative.yaml"}) {
    const std::string message = expect_input_error(dir / file);
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find("focal length must be positive"), std::string::npos) << message;
  }
}

TEST(CameraYaml, NaNIsRejected) {
  const auto dir = sar::test::scratch_dir("camera-nan");
  write(dir / "nan.yaml", yaml(".Nan"));
  const std::string message = expect_input_error(dir / "nan.yaml");
  EXPECT_NE(message.find("nan.yaml"), std::string::npos) << message;
  EXPECT_NE(message.find("fx"), std::string::npos) << message;
}

TEST(CameraYaml, MissingOrGarbageFileIsNamed) {
  const auto dir = sar::test::scratch_dir("camera-garbage");
  EXPECT_NE(expect_input_error(dir / "absent.yaml").find("absent.yaml"), std::string::npos);
  write(dir / "garbage.yaml", "this: [is not: {a calibration");
  EXPECT_NE(expect_input_error(dir / "garbage.yaml").find("garbage.yaml"), std::string::npos);
}

TEST(Camera, ConstructorNamesTheBadField) {
  CameraIntrinsics k = wide_angle();
  k.height_px = 0;
  EXPECT_THROW(Camera{k}, InputError);
  k = wide_angle();
  k.distortion[4] = std::nan("");
  try {
    Camera c{k};
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("distortion_coefficients[4]"), std::string::npos) << e.what();
  }
}

// A focal length of 1e-9 px (in metres, say) made a view of nearly 180 deg that located pixels
// kilometres away; an image of 2e9 px a side is no camera's either.
TEST(Camera, AViewTooWideForAPinholeOrAnImageTooBigIsRefused) {
  auto refusal = [](const CameraIntrinsics& k) {
    try {
      Camera c{k};
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CameraIntrinsics k = CameraIntrinsics::from_hfov(640, 512, deg_to_rad(50));
  k.fx_px = k.fy_px = 1e-9;
  EXPECT_NE(refusal(k).find("camera.camera_matrix.fx: the image's corner lies"), std::string::npos)
      << refusal(k);
  k = CameraIntrinsics::from_hfov(640, 512, deg_to_rad(160));  // 160 deg across: still a pinhole
  EXPECT_EQ(refusal(k), "");
  k = CameraIntrinsics::from_hfov(2000000000, 1, deg_to_rad(50));
  EXPECT_NE(refusal(k).find("camera.image_width: at most 65536 px"), std::string::npos) << refusal(k);
}

TEST(Camera, DistortedPixelRoundTripWithin1e6Px) {
  const Camera camera(wide_angle());
  double worst_px = 0;
  for (double v = 0; v <= 911; v += 911.0 / 12)
    for (double u = 0; u <= 1367; u += 1367.0 / 16) {
      const Eigen::Vector2d pixel(u, v);
      const auto back = camera.project_optical(camera.ray_optical(pixel) * 37.0);
      ASSERT_TRUE(back.has_value());
      worst_px = std::max(worst_px, (*back - pixel).norm());
    }
  EXPECT_LT(worst_px, 1e-6);
}

TEST(Camera, PinholeHandCase) {
  const Camera camera(CameraIntrinsics::from_hfov(768, 576, M_PI / 2));  // f = 384 px
  EXPECT_NEAR(camera.intrinsics().fx_px, 384.0, 1e-9);
  const Eigen::Vector3d centre = camera.ray_optical({383.5, 287.5});
  EXPECT_LT((centre - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const Eigen::Vector3d edge = camera.ray_optical({383.5 + 384.0, 287.5});
  EXPECT_NEAR(std::atan2(edge.x(), edge.z()), M_PI / 4, 1e-12);
  EXPECT_FALSE(camera.project_optical({0, 0, -1}).has_value());
  EXPECT_TRUE(camera.in_image({-0.5, 575.5}));
  EXPECT_FALSE(camera.in_image({768.0, 10}));
}

// A distortion no real lens has (it turns back inside the image) is refused; a valid one's fold
// outside the image still refuses to project what lies beyond it.
TEST(Camera, DistortionThatFoldsInsideTheImageIsRefused) {
  CameraIntrinsics k = CameraIntrinsics::from_hfov(640, 480, 60.0 * M_PI / 180.0);
  k.distortion = {-2.0, 0, 0, 0, 0};  // r (1 - 2 r^2) turns back at r = 0.41; the corner is at 0.72
  try {
    (void)Camera(k);
    FAIL() << "folding distortion accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("distortion_coefficients"), std::string::npos) << e.what();
  }
  k.distortion = {-0.2, 0, 0, 0, 0};  // folds at r = 1.29, beyond the corner (distorted 0.69)
  const Camera c(k);
  EXPECT_TRUE(c.project_optical({0.5, 0.3, 1.0}).has_value());
  EXPECT_FALSE(c.project_optical({1.5, 0.0, 1.0}).has_value());  // beyond the fold: would land inside
}

// A strong distortion that never folds (k1 > 0) defeats OpenCV's fixed-point inversion: pixel
// (0, 0) of a 50 deg camera with k1 = 100 came back as a ray 3.5 times too far out. Refused; a
// moderate one inverts, so every pixel's ray projects back onto it.
TEST(Camera, DistortionTooStrongToInvertIsRefused) {
  CameraIntrinsics k = CameraIntrinsics::from_hfov(640, 480, 50.0 * M_PI / 180.0);
  for (const double k1 : {15.0, 100.0, 1e6}) {
    k.distortion = {k1, 0, 0, 0, 0};
    try {
      (void)Camera(k);
      FAIL() << "k1 = " << k1 << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("too strong to invert"), std::string::npos) << e.what();
    }
  }
  k.distortion = {0.8, -0.3, 0.001, -0.002, 0.05};
  const Camera c(k);
  for (const Eigen::Vector2d& pixel :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(639, 479), Eigen::Vector2d(320, 10)})
    EXPECT_LT((*c.project_optical(c.ray_optical(pixel)) - pixel).norm(), 1e-6) << pixel.transpose();
}

// A resampled camera sees through each of its pixels what the original sees at the frame pixel
// cv::resize maps it to, distortion included, and keeps the original's fold.
TEST(Camera, ResampledSeesWhatTheOriginalSeesWhereResizePutsItsPixels) {
  const Camera frame(wide_angle());
  const Camera detector = frame.resampled(456, 304);
  EXPECT_EQ(detector.width_px(), 456);
  EXPECT_EQ(detector.height_px(), 304);
  const double sx = 1368.0 / 456, sy = 912.0 / 304;
  double worst_rad = 0;
  for (const Eigen::Vector2d& d :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(455, 303), Eigen::Vector2d(227.5, 151.5),
        Eigen::Vector2d(-0.5, 303.5), Eigen::Vector2d(400, 20)}) {
    const Eigen::Vector2d f((d.x() + 0.5) * sx - 0.5, (d.y() + 0.5) * sy - 0.5);
    worst_rad = std::max(worst_rad, (detector.ray_optical(d) - frame.ray_optical(f)).norm());  // unit rays
  }
  EXPECT_LT(worst_rad, 1e-9);
  EXPECT_NEAR(detector.resampled(1368, 912).intrinsics().cx_px, frame.intrinsics().cx_px, 1e-9);
  EXPECT_THROW((void)frame.resampled(0, 10), InputError);
}

}  // namespace
}  // namespace sar::geo
