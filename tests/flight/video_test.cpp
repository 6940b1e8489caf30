// Video with telemetry: each frame's state interpolated at its time (attitude by slerp, through
// the 360/0 wrap, longitude and pan through 180), a gap or the ends of the log drop the frame with the
// reason, the offset moves the clocks; and a real video file (OpenCV's vtest.avi) read frame by frame.
#include <sar/flight/source.hpp>
#include <sar/flight/video.hpp>
#include <sar/geo/error.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

fs::path camera_yaml(const fs::path& dir, int w, int h) {
  const fs::path f = dir / "camera.yaml";
  geo::Camera(geo::CameraIntrinsics::from_hfov(w, h, geo::deg_to_rad(40))).save_yaml(f);
  return f;
}

double yaw_at(double t_s) { return 350.0 + 8.0 * (t_s + 0.5); }  // through north: 350 .. 378 (= 18)
double lat_at(double t_s) { return 55.7 + 1e-5 * t_s; }
// Over the antimeridian (179.99998 .. 180.00005, written as -179.99995), the pan through 180 deg.
double lon_at(double t_s) { return 179.99998 + 2e-5 * t_s; }
double pan_at(double t_s) { return 170.0 + 8.0 * (t_s + 0.5); }

// 40 grey frames at 10 fps, and a log at 7 Hz from -0.5 s to 3.0 s missing 1.5-2.4 s.
void write_flight(const fs::path& dir) {
  cv::VideoWriter w((dir / "thermal.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, {320, 256});
  ASSERT_TRUE(w.isOpened());
  for (int k = 0; k < 40; ++k) {
    cv::Mat f(256, 320, CV_8UC3, cv::Scalar::all(60));
    cv::circle(f, {8 * k, 128}, 10, cv::Scalar::all(220), -1);
    w.write(f);
  }
  std::ofstream csv(dir / "thermal.csv");
  csv << "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg,pan_deg,tilt_deg\n";
  for (double t = -0.5; t <= 3.0 + 1e-9; t += 1.0 / 7.0) {
    if (t > 1.5 && t < 2.4) continue;
    char row[256];
    double yaw = yaw_at(t);
    if (yaw > 360) yaw -= 360;  // as a log writes headings
    std::snprintf(row, sizeof row, "%.9f,%.12f,%.12f,100,0,0,%.9f,%.9f,-90\n", t, lat_at(t),
                  std::remainder(lon_at(t), 360.0), yaw, std::remainder(pan_at(t), 360.0));
    csv << row;
  }
  csv << "1.0,not-a-number,13.4,100,0,0,0,0,-90\n";  // out of order and bad: left out, counted
}

TEST(Video, EachFrameGetsTheTelemetryAtItsTime) {
  const fs::path dir = sar::test::scratch_dir("video-telemetry");
  write_flight(dir);
  ReadOptions o;
  o.thermal_camera = camera_yaml(dir, 320, 256);
  o.time_offset_s = 0.2;  // the log's clock runs 0.2 s behind the video's
  o.max_telemetry_gap_s = 0.5;
  const Flight f = read_flight(dir / "thermal.avi", o);
  EXPECT_EQ(f.kind, "video");
  EXPECT_EQ(f.thermal.encoding, ThermalEncoding::gray8);
  ASSERT_TRUE(f.telemetry);
  EXPECT_EQ(f.telemetry->rows_left_out(), 1);
  FrameSource source(f);
  int used = 0, gaps = 0, beyond = 0;
  while (const auto frame = source.next()) {
    const double t_video = frame->index / 10.0, t_log = t_video - 0.2;
    EXPECT_NEAR(frame->record.t_s, t_video, 1e-9);
    if (!frame->dropped.empty()) {
      gaps += frame->dropped.find("gap") != std::string::npos;
      beyond += frame->dropped.find("no telemetry") != std::string::npos;
      continue;
    }
    ++used;
    EXPECT_EQ(frame->thermal.type(), CV_8UC1);
    EXPECT_NEAR(frame->record.position.lat_deg, lat_at(t_log), 1e-11) << t_video;
    // Slerp through north: the heading between 358 and 2 deg is near 0, not near 180.
    const double expected = std::remainder(yaw_at(t_log), 360.0);
    EXPECT_NEAR(std::remainder(geo::rad_to_deg(frame->record.vehicle.yaw_rad) - expected, 360.0), 0.0, 1e-6) << t_video;
    EXPECT_NEAR(geo::rad_to_deg(frame->record.ptu.tilt_rad), -90.0, 1e-9);
    // Longitude and pan the short way round the 180 deg meridian.
    EXPECT_NEAR(std::remainder(frame->record.position.lon_deg - lon_at(t_log), 360.0), 0.0, 1e-9) << t_video;
    EXPECT_LE(std::abs(frame->record.position.lon_deg), 180.0);
    EXPECT_NEAR(std::remainder(geo::rad_to_deg(frame->record.ptu.pan_rad) - pan_at(t_log), 360.0), 0.0, 1e-6)
        << t_video;
  }
  // Video 0..3.9 s is log -0.2..3.7 s; the log's last sample is at -0.5 + 24/7 = 2.93 s, so
  // frames from 3.2 s on (8) are beyond it; the gap 1.5-2.4 s drops some more.
  EXPECT_EQ(beyond, 8);
  EXPECT_GE(gaps, 8);
  EXPECT_EQ(used + gaps + beyond, 40);
  fs::remove_all(dir);
}

TEST(Video, BadInputNamesTheFile) {
  const fs::path dir = sar::test::scratch_dir("video-bad");
  write_flight(dir);
  ReadOptions o;
  EXPECT_THROW((void)read_flight(dir / "thermal.avi", o), InputError);  // no calibration
  o.thermal_camera = camera_yaml(dir, 320, 256);
  o.telemetry = dir / "absent.csv";
  EXPECT_THROW((void)read_flight(dir / "thermal.avi", o), InputError);
  {
    std::ofstream bad(dir / "bad.csv");
    bad << "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg,pan_deg,tilt_deg\n0,55,13,100,0,0,0,0,-90\n";
  }
  o.telemetry = dir / "bad.csv";
  try {
    (void)read_flight(dir / "thermal.avi", o);
    ADD_FAILURE() << "one sample accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv"), std::string::npos) << e.what();
  }
  {
    std::ofstream junk(dir / "junk.avi");
    junk << "not a video";
  }
  o.telemetry = dir / "thermal.csv";
  EXPECT_THROW((void)read_flight(dir / "junk.avi", o), InputError);
  fs::remove_all(dir);
}

TEST(Video, RealVideoFileReadsFrameByFrame) {
  const fs::path vtest = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";
  const fs::path cached = fs::path(SAR_SOURCE_DIR) / ".cache/opencv-doc" / vtest.relative_path();
  const fs::path video = fs::exists(vtest) ? vtest : cached;
  if (!fs::exists(video)) GTEST_SKIP() << "vtest.avi (Debian opencv-doc) not found at " << vtest << " or " << cached;
  const fs::path dir = sar::test::scratch_dir("video-real");
  {
    std::ofstream csv(dir / "vtest.csv");
    csv << "t_s,lat_deg,lon_deg,alt_m,gimbal_roll_deg,gimbal_pitch_deg,gimbal_yaw_deg\n";
    for (int k = 0; k <= 90; ++k) csv << k << "," << 55.7 + 1e-6 * k << ",13.4,100,0,-45," << k << "\n";
  }
  // A colour camera's video, in grey as a thermal camera's would be: its frames re-encoded.
  const fs::path grey = dir / "vtest-grey.avi";
  {
    cv::VideoCapture in(video.string(), cv::CAP_FFMPEG);
    cv::VideoWriter out(grey.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), in.get(cv::CAP_PROP_FPS), {768, 576});
    ASSERT_TRUE(in.isOpened() && out.isOpened());
    for (cv::Mat f, g, bgr; in.read(f);) {
      cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
      cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
      out.write(bgr);
    }
  }
  ReadOptions o;
  o.thermal_camera = camera_yaml(dir, 768, 576);
  o.telemetry = dir / "vtest.csv";
  const Flight f = read_flight(grey, o);
  EXPECT_EQ(f.thermal.encoding, ThermalEncoding::gray8);
  EXPECT_EQ(f.pointing, Pointing::gimbal_world);
  FrameSource source(f);
  EXPECT_EQ(source.expected_frames(), 795);
  long frames = 0, used = 0;
  while (const auto frame = source.next()) {
    ++frames;
    if (!frame->dropped.empty()) continue;
    ++used;
    EXPECT_EQ(frame->thermal.size(), cv::Size(768, 576));
    EXPECT_NEAR(geo::rad_to_deg(frame->record.gimbal.yaw_rad), frame->record.t_s, 1e-6);
  }
  EXPECT_EQ(frames, 795);
  EXPECT_EQ(used, 795);  // 10 fps over 79.5 s, inside the 90 s log
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sar::flight
