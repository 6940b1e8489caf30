// The recorder behind `sar mission run --record`.
#include <sar/flight/recorder.hpp>
#include <sar/geo/error.hpp>

#include "csv.hpp"

#include <opencv2/imgcodecs.hpp>

#include <cstdio>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

// Every digit a double has, so a replay reads back the same number (NaN and inf as written).
std::string exact(double v) {
  if (std::isnan(v)) return "nan";
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

void write_json(const fs::path& file, const nlohmann::json& j) {
  std::ofstream out(file);
  out << j.dump(2) << "\n";
  if (!out) throw InputError(file.string() + ": cannot write");
}

}  // namespace

FlightWriter::FlightWriter(const fs::path& dir, const RecordingHeader& h) : dir_(fs::absolute(dir)), pointing_(h.pointing) {
  std::error_code ec;
  if (fs::exists(dir_, ec) && !(fs::is_directory(dir_, ec) && fs::is_empty(dir_, ec)))
    throw InputError(dir_.string() + ": exists and is not an empty folder");
  fs::create_directories(dir_ / "thermal", ec);
  if (ec) throw InputError(dir_.string() + ": cannot create (" + ec.message() + ")");
  const bool colour = !h.colour_calibration.empty();
  if (colour) fs::create_directories(dir_ / "colour", ec);
  fs::copy_file(h.thermal_calibration, dir_ / "thermal.yaml", fs::copy_options::overwrite_existing, ec);
  if (ec) throw InputError(h.thermal_calibration.string() + ": cannot copy into the recording (" + ec.message() + ")");
  nlohmann::json cameras = {{"thermal", {{"calibration", "thermal.yaml"}, {"encoding", to_string(h.thermal_encoding)}}}};
  if (colour) {
    fs::copy_file(h.colour_calibration, dir_ / "colour.yaml", fs::copy_options::overwrite_existing, ec);
    if (ec) throw InputError(h.colour_calibration.string() + ": cannot copy into the recording (" + ec.message() + ")");
    cameras["colour"] = {{"calibration", "colour.yaml"},
                         {"offset_m", {h.colour_offset_m.x(), h.colour_offset_m.y(), h.colour_offset_m.z()}}};
  }
  nlohmann::json doc = {{"format", "sar-flight"},
                        {"version", 1},
                        {"vehicle_id", h.vehicle_id},
                        {"altitude_datum", "ellipsoid"},
                        {"ground_alt_m", h.ground_alt_m},
                        {"origin", {{"lat", h.origin.lat_deg}, {"lon", h.origin.lon_deg}, {"alt_m", h.origin.alt_m}}},
                        {"pointing", to_string(h.pointing)},
                        {"cameras", cameras},
                        {"frames", "frames.csv"},
                        {"mission", h.mission}};
  if (!h.truth.is_null()) {
    write_json(dir_ / "truth.geojson", h.truth);
    doc["truth"] = "truth.geojson";
  }
  write_json(dir_ / "flight.json", doc);
  csv_.open(dir_ / "frames.csv");
  if (!csv_) throw InputError((dir_ / "frames.csv").string() + ": cannot write");
  csv_.precision(17);
  const auto& columns = frame_columns(h.pointing);
  for (std::size_t i = 0; i < columns.size(); ++i) csv_ << (i ? "," : "") << columns[i];
  csv_ << "\n";
  csv_.flush();
}

void FlightWriter::add(double t_s, const cv::Mat& thermal, const cv::Mat& colour, const geo::Geodetic& position,
                       const geo::Attitude& vehicle, const geo::PtuAngles& ptu, const geo::GimbalAttitude& gimbal) {
  char name[32];
  std::snprintf(name, sizeof name, "%06ld.png", frames_);
  const std::vector<int> fast = {cv::IMWRITE_PNG_COMPRESSION, 1};
  const fs::path thermal_file = fs::path("thermal") / name;
  if (!cv::imwrite((dir_ / thermal_file).string(), thermal, fast))
    throw InputError((dir_ / thermal_file).string() + ": cannot write");
  fs::path colour_file;
  if (!colour.empty()) {
    colour_file = fs::path("colour") / name;
    if (!cv::imwrite((dir_ / colour_file).string(), colour, fast))
      throw InputError((dir_ / colour_file).string() + ": cannot write");
  }
  using geo::rad_to_deg;
  csv_ << exact(t_s) << "," << csv::field(thermal_file.string()) << "," << csv::field(colour_file.string()) << ","
       << exact(position.lat_deg) << "," << exact(position.lon_deg) << "," << exact(position.alt_m) << ","
       << exact(rad_to_deg(vehicle.roll_rad)) << "," << exact(rad_to_deg(vehicle.pitch_rad)) << ","
       << exact(rad_to_deg(vehicle.yaw_rad));
  if (pointing_ == Pointing::ptu) {
    csv_ << "," << exact(rad_to_deg(ptu.pan_rad)) << "," << exact(rad_to_deg(ptu.tilt_rad));
  } else {
    csv_ << "," << exact(rad_to_deg(gimbal.roll_rad)) << "," << exact(rad_to_deg(gimbal.pitch_rad)) << ","
         << exact(rad_to_deg(gimbal.yaw_rad));
  }
  csv_ << "\n";
  csv_.flush();
  if (!csv_) throw InputError((dir_ / "frames.csv").string() + ": cannot write");
  ++frames_;
}

}  // namespace sar::flight
