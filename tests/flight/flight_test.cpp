// The project's flight folder: what the recorder writes reads back exactly, and every kind of bad
// row is a dropped frame naming the file, line and column, while a bad folder is an error.
#include <sar/flight/recorder.hpp>
#include <sar/flight/source.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/jpeg.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

const fs::path kPal = fs::path(SAR_SOURCE_DIR) / "data/cameras/pal-50deg.yaml";

cv::Mat thermal_frame(int k) {
  cv::Mat m(576, 768, CV_8UC1);
  cv::randu(m, cv::Scalar(0), cv::Scalar(255));
  m.at<uchar>(0, 0) = static_cast<uchar>(k);
  return m;
}

RecordingHeader header() {
  RecordingHeader h;
  h.vehicle_id = "uav7";
  h.thermal_calibration = kPal;
  h.colour_calibration = kPal;
  h.colour_offset_m = {0, 0.12, 0};
  h.origin = {55.703, 13.405, 60.0};
  h.ground_alt_m = 60.0;
  h.mission = {{"name", "test"}};
  return h;
}

void write_text(const fs::path& f, const std::string& text) {
  std::ofstream out(f);
  out << text;
}

TEST(FlightFolder, WhatTheRecorderWritesReadsBackExactly) {
  const fs::path dir = sar::test::scratch_dir("flight-roundtrip") / "uav7";
  std::vector<cv::Mat> thermal, colour;
  {
    FlightWriter w(dir, header());
    for (int k = 0; k < 3; ++k) {
      thermal.push_back(thermal_frame(k));
      colour.push_back(cv::Mat(576, 768, CV_8UC3, cv::Scalar(k, 2 * k, 3 * k)));
      // Numbers no decimal text of fewer than 17 digits carries exactly.
      w.add(0.1 * k + 1.0 / 3.0, thermal.back(), colour.back(), {55.703 + 1e-7 / 3 * k, 13.405 + 1e-7 / 7, 100.0 / 3},
            {0.01 * k, -0.02, 2.0 / 3.0}, {0.1, -M_PI / 2 + 1e-3}, {});
    }
    EXPECT_EQ(w.frames(), 3);
    EXPECT_THROW(FlightWriter(dir, header()), InputError);  // not empty
  }
  const Flight f = read_flight(dir);
  EXPECT_EQ(f.kind, "sar-flight");
  EXPECT_EQ(f.vehicle_id, "uav7");
  EXPECT_EQ(f.pointing, Pointing::ptu);
  ASSERT_TRUE(f.colour_camera.has_value());
  EXPECT_DOUBLE_EQ(f.colour_offset_m.y(), 0.12);
  ASSERT_TRUE(f.origin && f.ground_alt_m);
  EXPECT_EQ(f.mission.value("name", ""), "test");
  ASSERT_EQ(f.frames.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const FrameRecord& r = f.frames[static_cast<std::size_t>(k)];
    EXPECT_TRUE(r.problem.empty()) << r.problem;
    EXPECT_EQ(r.t_s, 0.1 * k + 1.0 / 3.0);
    EXPECT_EQ(r.position.lat_deg, 55.703 + 1e-7 / 3 * k);
    EXPECT_EQ(r.position.alt_m, 100.0 / 3);
    EXPECT_NEAR(r.vehicle.yaw_rad, 2.0 / 3.0, 1e-15);
    EXPECT_NEAR(r.ptu.tilt_rad, -M_PI / 2 + 1e-3, 1e-15);
  }
  FrameSource source(f);
  EXPECT_EQ(source.expected_frames(), 3);
  for (int k = 0; k < 3; ++k) {
    const auto frame = source.next();
    ASSERT_TRUE(frame.has_value());
    EXPECT_TRUE(frame->dropped.empty()) << frame->dropped;
    EXPECT_EQ(cv::norm(frame->thermal, thermal[static_cast<std::size_t>(k)], cv::NORM_INF), 0.0);  // lossless
    EXPECT_EQ(cv::norm(frame->colour, colour[static_cast<std::size_t>(k)], cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(source.next().has_value());
  fs::remove_all(dir.parent_path());
}

// A folder with flight.json and a frames.csv of the given rows (the images: two real files).
fs::path folder_with_rows(const std::string& name, const std::string& header_line, const std::vector<std::string>& rows,
                          const std::string& flight_extra = "") {
  const fs::path dir = sar::test::scratch_dir(name);
  fs::copy_file(kPal, dir / "thermal.yaml");
  cv::imwrite((dir / "a.png").string(), thermal_frame(1));
  write_text(dir / "flight.json", R"({"format": "sar-flight", "version": 1, "pointing": "ptu", "ground_alt_m": 0,
    "cameras": {"thermal": {"calibration": "thermal.yaml"}})" + flight_extra + "}");
  std::string text = header_line + "\n";
  for (const auto& r : rows) text += r + "\n";
  write_text(dir / "frames.csv", text);
  return dir;
}

const std::string kHeader = "t_s,thermal_file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg,pan_deg,tilt_deg";

// Each frame's problem starts with its expected text ("": none).
void expect_problems(const Flight& f, const std::vector<std::string>& expect) {
  ASSERT_EQ(f.frames.size(), expect.size());
  for (std::size_t i = 0; i < expect.size(); ++i) {
    if (expect[i].empty()) {
      EXPECT_TRUE(f.frames[i].problem.empty()) << i << ": " << f.frames[i].problem;
    } else {
      EXPECT_EQ(f.frames[i].problem.rfind(expect[i], 0), 0u) << i << ": " << f.frames[i].problem;
    }
  }
}

// One time typed three hours out (10838.32 for 38.32) made every later row "time backwards": 1122
// of 1423 frames dropped and 3 of 12 bodies found. The glitch is the frame dropped.
TEST(FlightFolder, OneTimeFarOutOfLineDropsItselfNotTheFramesAfterIt) {
  const fs::path dir =
      folder_with_rows("flight-time-spike", kHeader,
                       {"0.0,a.png,55.7,13.4,100,0,0,0,0,-90", "0.1,a.png,55.7,13.4,100,0,0,0,0,-90",
                        "10800.2,a.png,55.7,13.4,100,0,0,0,0,-90",  // the glitch
                        "0.3,a.png,55.7,13.4,100,0,0,0,0,-90",
                        "0.3,a.png,55.7,13.4,100,0,0,0,0,-90",  // repeated
                        "0.4,a.png,55.7,13.4,100,0,0,0,0,-90",
                        "0.35,a.png,55.7,13.4,100,0,0,0,0,-90",  // backwards
                        "0.5,a.png,55.7,13.4,100,0,0,0,0,-90"});
  const Flight f = read_flight(dir);
  ASSERT_EQ(f.frames.size(), 8u);
  const std::vector<std::string> expect = {
      "",
      "",
      "time out of order: frames.csv line 4, column t_s: 10800.2 s",
      "",
      "time backwards: frames.csv line 6, column t_s: 0.3 s is not after the previous frame's 0.3 s",
      "",
      "time backwards: frames.csv line 8, column t_s: 0.35 s",
      ""};
  expect_problems(f, expect);
}

// Six fixes 1000 m off in a flight at 25 Hz (the probe's frames.csv), and one at the start: each
// drops itself, the track around them stays. A gap of a minute covering 2 km (33 m/s, a recording
// paused on a transit) is no jump.
TEST(FlightFolder, APositionJumpDropsItselfNotTheTrack) {
  std::vector<std::string> rows;
  std::vector<std::string> expect;
  const auto row = [&](double t_s, double north_m, const std::string& problem) {
    char text[128];
    std::snprintf(text, sizeof text, "%.2f,a.png,%.9f,13.4,100,0,0,0,0,-90", t_s, 55.7 + north_m / 111'320.0);
    rows.push_back(text);
    expect.push_back(problem);
  };
  row(0.0, 5000.0, "position jump: frames.csv line 2: 4999 m from the flight's track in 0.04 s");
  for (int k = 1; k < 40; ++k) {
    const double t_s = 0.04 * k, north_m = 10.0 * t_s;  // 10 m/s
    row(t_s, k >= 20 && k < 26 ? north_m + 1000.0 : north_m + (k % 2 ? 1.5 : -1.5),
        k >= 20 && k < 26 ? "position jump: frames.csv line " + std::to_string(k + 2) + ": " : "");
  }
  row(61.6, 2016.0, "");  // a minute later, 2 km on
  row(61.64, 2016.4, "");
  const Flight f = read_flight(folder_with_rows("flight-position-jump", kHeader, rows));
  expect_problems(f, expect);
}

TEST(FlightFolder, ABadRowIsADroppedFrameNamingLineAndColumn) {
  const fs::path dir = folder_with_rows("flight-bad-rows", kHeader,
                                        {"0.0,a.png,55.7,13.4,100,0,0,0,0,-90",      // good
                                         "0.1,a.png,55.7,13.4,100,nan,0,0,0,-90",    // NaN roll
                                         "0.2,a.png,55.7,13.4,100,0,0,abc,0,-90",    // not a number
                                         "0.3,a.png,55.7,13.4,100,0,0,0,0,-90",      // good
                                         "0.25,a.png,55.7,13.4,100,0,0,0,0,-90",     // time going backwards
                                         "0.4,a.png,95.0,13.4,100,0,0,0,0,-90",      // latitude out of range
                                         "0.5,missing.png,55.7,13.4,100,0,0,0,0,-90",  // no image
                                         "0.6,a.png,55.7,13.4,100,0,120,0,0,-90",    // pitch beyond 90
                                         "0.7,a.png,55.7,13.4,100,0,0,0,0,-90"});    // good
  const Flight f = read_flight(dir);
  ASSERT_EQ(f.frames.size(), 9u);
  const std::vector<std::string> expect = {"",
                                           "bad value: frames.csv line 3, column roll_deg: not finite",
                                           "bad value: frames.csv line 4, column yaw_deg: 'abc' is not a number",
                                           "",
                                           "time backwards: frames.csv line 6, column t_s:",
                                           "bad value: frames.csv line 7, column lat_deg:",
                                           "",
                                           "bad value: frames.csv line 9, column pitch_deg:",
                                           ""};
  expect_problems(f, expect);
  FrameSource source(f);
  int used = 0, dropped = 0;
  std::string missing;
  while (const auto frame = source.next()) {
    if (frame->dropped.empty()) {
      ++used;
      EXPECT_EQ(frame->thermal.type(), CV_8UC1);
    } else {
      ++dropped;
      if (frame->index == 6) missing = frame->dropped;
    }
  }
  EXPECT_EQ(used, 3);
  EXPECT_EQ(dropped, 6);
  EXPECT_NE(missing.find("missing.png"), std::string::npos) << missing;
  fs::remove_all(dir);
}

// A clock of Unix seconds is a clock; a time past the year 2286 is refused as it was written.
TEST(FlightFolder, UnixSecondsAreATimeAndAnOutOfRangeOneReadsAsWritten) {
  const fs::path dir = folder_with_rows(
      "flight-unix-clock", kHeader,
      {"1766394000.04,a.png,55.7,13.4,100,0,0,0,0,-90", "1766394000.08,a.png,55.7,13.4,100,0,0,0,0,-90",
       "10000000028.3,a.png,55.7,13.4,100,0,0,0,0,-90"});
  const Flight f = read_flight(dir);
  ASSERT_EQ(f.frames.size(), 3u);
  EXPECT_TRUE(f.frames[0].problem.empty()) << f.frames[0].problem;
  EXPECT_TRUE(f.frames[1].problem.empty()) << f.frames[1].problem;
  EXPECT_NEAR(f.frames[1].t_s - f.frames[0].t_s, 0.04, 1e-6);
  EXPECT_EQ(f.frames[2].problem,
            "bad value: frames.csv line 4, column t_s: 10000000028.3 is outside [-1e+10, 1e+10]");
  fs::remove_all(dir);
}

TEST(FlightFolder, ABadFolderIsAnErrorNamingTheFileAndKey) {
  auto message = [](const fs::path& dir) {
    try {
      (void)read_flight(dir);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(read)");
  };
  const std::string good_row = "0.0,a.png,55.7,13.4,100,0,0,0,0,-90";
  // A column the pointing needs is missing; an unknown column; a repeated one; a short row.
  EXPECT_NE(message(folder_with_rows("f1", "t_s,thermal_file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg,pan_deg",
                                     {"0,a.png,55.7,13.4,100,0,0,0,0"}))
                .find("column tilt_deg is missing"),
            std::string::npos);
  EXPECT_NE(message(folder_with_rows("f2", kHeader + ",speed", {good_row + ",3"})).find("column speed"), std::string::npos);
  EXPECT_NE(message(folder_with_rows("f3", kHeader + ",t_s", {good_row + ",0"})).find("appears twice"), std::string::npos);
  EXPECT_NE(message(folder_with_rows("f4", kHeader, {"0.0,a.png,55.7"})).find("line 2: 3 cells"), std::string::npos);
  EXPECT_NE(message(folder_with_rows("f5", kHeader, {"0.0,\"a.png,55.7"})).find("quote"), std::string::npos);
  EXPECT_NE(message(folder_with_rows("f6", kHeader, {good_row}, R"(, "version": 2)")).find("version"), std::string::npos);
  EXPECT_NE(message(folder_with_rows("f7", kHeader, {good_row}, R"(, "pointing": "sideways")")).find("pointing"),
            std::string::npos);
  EXPECT_NE(message(folder_with_rows("f8", kHeader, {good_row}, R"(, "speed": 3)")).find("flight.speed: unknown key"),
            std::string::npos);
  const fs::path empty = sar::test::scratch_dir("f9");
  write_text(empty / "flight.json", "{\"format\": \"sar-flight\",");
  EXPECT_NE(message(empty).find("not valid JSON"), std::string::npos);
  EXPECT_NE(message(empty / "nothing-here").find("no such file"), std::string::npos);
}

TEST(FlightFolder, SeveralFlightsInOneRecording) {
  const fs::path root = sar::test::scratch_dir("flight-several");
  {
    RecordingHeader h = header();
    FlightWriter a(root / "uav1", h);
    h.vehicle_id = "uav2";
    FlightWriter b(root / "uav2", h);
  }
  fs::create_directories(root / "other");
  const auto found = flights_in(root);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].filename(), "uav1");
  EXPECT_TRUE(flights_in(root / "uav1").empty());  // a flight itself
  EXPECT_EQ(read_flight(found[1]).vehicle_id, "uav2");
  EXPECT_TRUE(read_flight(found[1]).frames.empty());
  fs::remove_all(root);
}

// What a careless or hostile file does (the classes a probe of the readers found).
TEST(FlightFolder, HostileValuesAreRefusedNotGuessed) {
  const std::string good = "0.0,a.png,55.7,13.4,100,0,0,0,0,-90";
  // Hexadecimal, spaces around a number: not the decimals the format states.
  const Flight hex = read_flight(folder_with_rows("h1", kHeader, {"0.0,a.png,0x2F,13.4,100,0,0,0,0,-90",
                                                                   "0.1,a.png, 55.7,13.4,100,0,0,0,0,-90", good}));
  EXPECT_NE(hex.frames[0].problem.find("'0x2F' is not a number"), std::string::npos) << hex.frames[0].problem;
  EXPECT_NE(hex.frames[1].problem.find("is not a number"), std::string::npos) << hex.frames[1].problem;
  // ", " between every cell: the first one read is named (it was the last, alt_m, as if latitude
  // and longitude had been read), and the blank is said.
  const Flight spaced =
      read_flight(folder_with_rows("h1s", kHeader, {"0.0,a.png, 55.7, 13.4, 100,0,0,0,0,-90", good}));
  EXPECT_NE(spaced.frames[0].problem.find("column lat_deg: ' 55.7' is not a number (a blank around it"),
            std::string::npos)
      << spaced.frames[0].problem;
  auto refused = [](const fs::path& dir, const std::string& what) {
    try {
      (void)read_flight(dir);
    } catch (const InputError& e) {
      return std::string(e.what()).find(what) != std::string::npos ? std::string() : std::string(e.what());
    }
    return std::string("(read)");
  };
  // A vehicle id names files: no path in it.
  EXPECT_EQ(refused(folder_with_rows("h2", kHeader, {good}, R"(, "vehicle_id": "../../esc")"), "flight.vehicle_id"), "");
  EXPECT_EQ(refused(folder_with_rows("h3", kHeader, {good}, R"(, "start_utc": "yesterday")"), "flight.start_utc"), "");
  EXPECT_EQ(refused(folder_with_rows("h4", kHeader, {good}, R"(, "notes": [1])"), "flight.notes[0]"), "");
  EXPECT_EQ(refused(folder_with_rows("h5", "0.0,a.png,55.7,13.4,100,0,0,0,0,-90", {good}), "must name the columns"), "");
  // A byte-order mark before the header is no part of its first column.
  EXPECT_EQ(read_flight(folder_with_rows("h6", "\xEF\xBB\xBF" + kHeader, {good})).frames.size(), 1u);
  // A mask over (nearly) everything leaves nothing to search.
  const fs::path all = folder_with_rows("h7", kHeader, {good});
  write_text(all / "flight.json", R"({"format": "sar-flight", "version": 1, "pointing": "ptu", "ground_alt_m": 0,
    "cameras": {"thermal": {"calibration": "thermal.yaml", "mask": [[0, 0, 768, 576]]}}})");
  try {
    FrameSource source(read_flight(all));
    ADD_FAILURE() << "a mask over the whole frame accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("covers 100 %"), std::string::npos) << e.what();
  }
}

TEST(FlightFolder, AColourImageInAGreyFlightIsAWrongImage) {
  const fs::path dir = folder_with_rows("h8", kHeader, {"0.0,c.png,55.7,13.4,100,0,0,0,0,-90"});
  cv::Mat colour(576, 768, CV_8UC3, cv::Scalar(10, 120, 240));
  cv::imwrite((dir / "c.png").string(), colour);
  FrameSource source(read_flight(dir));
  const auto frame = source.next();
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->dropped.rfind("wrong image", 0), 0u) << frame->dropped;
  fs::remove_all(dir);
}

// A JPEG is cut short when it ends before its end-of-image marker; baseline, progressive, one
// with bytes appended after the marker (a camera's trailer, itself holding FF DA) are whole, and
// a PNG named .jpg is not a JPEG to judge.
TEST(JpegFile, CutShortOnlyWhenItEndsBeforeItsEndOfImageMarker) {
  const auto dir = sar::test::scratch_dir("jpeg-whole");
  cv::Mat noise(256, 320, CV_8UC3);
  cv::randu(noise, 0, 255);
  const auto base = dir / "base.jpg", progressive = dir / "progressive.jpg", trailer = dir / "trailer.jpg";
  ASSERT_TRUE(cv::imwrite(base.string(), noise));
  ASSERT_TRUE(cv::imwrite(progressive.string(), noise, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  fs::copy_file(base, trailer);
  std::ofstream(trailer, std::ios::app | std::ios::binary) << std::string("\xFF\xDA\x00\x08junk", 8);
  EXPECT_FALSE(geo::jpeg_cut_short(base));
  EXPECT_FALSE(geo::jpeg_cut_short(progressive));
  EXPECT_FALSE(geo::jpeg_cut_short(trailer));
  for (const auto& whole : {base, progressive}) {
    const auto cut = dir / ("cut-" + whole.filename().string());
    fs::copy_file(whole, cut);
    fs::resize_file(cut, fs::file_size(whole) * 6 / 10);
    EXPECT_TRUE(geo::jpeg_cut_short(cut)) << cut;
    fs::resize_file(cut, fs::file_size(whole) - 2);  // all but the end-of-image marker
    EXPECT_TRUE(geo::jpeg_cut_short(cut)) << cut;
  }
  const auto png = dir / "png.jpg";
  ASSERT_TRUE(cv::imwrite((dir / "a.png").string(), noise));
  fs::rename(dir / "a.png", png);
  EXPECT_FALSE(geo::jpeg_cut_short(png));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sar::flight
