// DJI stills: XMP and EXIF through Exiv2, pairing by file name, intrinsics from EXIF.
#include <sar/flight/dji.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/jpeg.hpp>
#include <sar/geo/numbers.hpp>

#include <exiv2/exiv2.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <mutex>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

void init_exiv2() {
  static std::once_flag once;
  std::call_once(once, [] {
    Exiv2::XmpParser::initialize();
    // DJI's namespace, so its tags read the same whether or not a file declares it first.
    try {
      Exiv2::XmpProperties::registerNs("http://www.dji.com/drone-dji/1.0/", "drone-dji");
    } catch (const Exiv2::Error&) {
      // already registered under that prefix
    }
    Exiv2::LogMsg::setLevel(Exiv2::LogMsg::mute);
  });
}

// A signed decimal number as DJI writes them ("+51.3661299"); nothing when not one.
std::optional<double> number(const std::string& text) {
  const auto v = geo::parse_decimal(text);
  return v && std::isfinite(*v) ? v : std::nullopt;
}

// A rational or integer EXIF value as a double.
std::optional<double> exif_number(const Exiv2::ExifData& exif, const char* key) {
  const auto it = exif.findKey(Exiv2::ExifKey(key));
  if (it == exif.end() || it->count() == 0) return std::nullopt;
  const Exiv2::Rational r = it->toRational(0);
  if (r.second == 0) return std::nullopt;
  const double v = static_cast<double>(r.first) / r.second;
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

std::string exif_text(const Exiv2::ExifData& exif, const char* key) {
  const auto it = exif.findKey(Exiv2::ExifKey(key));
  return it == exif.end() ? "" : it->toString();
}

std::string xmp_text(const Exiv2::XmpData& xmp, const std::string& key) {
  const auto it = xmp.findKey(Exiv2::XmpKey(key));
  return it == xmp.end() ? "" : it->toString();
}

// "2022-06-02T14:35:32+02:00" (XMP) or "2022:06:02 14:35:32" (EXIF, local time): seconds since
// 1970. A time without a zone is taken as UTC (only differences of it are used).
std::optional<double> parse_time(const std::string& text, const std::string& subsec) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0;
  double s = 0;
  char sep1 = 0, sep2 = 0, t = 0;
  int consumed = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c%d%c%d:%d:%lf%n", &y, &sep1, &mo, &sep2, &d, &t, &h, &mi, &s, &consumed) < 9)
    return std::nullopt;
  if (y < 2000 || y > 2100 || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || !(s >= 0 && s < 61))
    return std::nullopt;
  std::tm tm{};
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  double epoch = static_cast<double>(timegm(&tm)) + s;
  const std::string zone = text.substr(static_cast<std::size_t>(consumed));
  int zh = 0, zm = 0;
  char sign = 0;
  if (zone.size() >= 6 && std::sscanf(zone.c_str(), "%c%d:%d", &sign, &zh, &zm) == 3 && (sign == '+' || sign == '-'))
    epoch -= (sign == '+' ? 1 : -1) * (zh * 3600.0 + zm * 60.0);
  if (!subsec.empty() && s == std::floor(s)) {
    if (const auto f = number("0." + subsec)) epoch += *f;
  }
  return epoch;
}

// DJI_<date><time>_<sequence>_<T|R|W|Z|V>.JPG -> (capture key, role letter).
std::optional<std::pair<std::string, char>> dji_name(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (ext != ".JPG" && ext != ".JPEG") return std::nullopt;
  const std::string stem = file.stem().string();
  const auto us = stem.rfind('_');
  if (us == std::string::npos || us + 2 != stem.size()) return std::nullopt;
  const char role = static_cast<char>(std::toupper(static_cast<unsigned char>(stem.back())));
  return std::make_pair(stem.substr(0, us), role);
}

}  // namespace

DjiStill read_dji_still(const fs::path& file) {
  init_exiv2();
  DjiStill s;
  s.file = fs::absolute(file);
  const std::string name = file.string();
  std::unique_ptr<Exiv2::Image> image;
  try {
    auto opened = Exiv2::ImageFactory::open(name);
    image.reset(opened.release());
    image->readMetadata();
  } catch (const Exiv2::Error& e) {
    throw InputError(name + ": cannot read its metadata (" + e.what() + ")");
  }
  const Exiv2::XmpData& xmp = image->xmpData();
  const Exiv2::ExifData& exif = image->exifData();
  if (std::none_of(xmp.begin(), xmp.end(), [](const Exiv2::Xmpdatum& d) { return d.groupName() == "drone-dji"; }))
    throw InputError(name + ": no DJI XMP metadata (drone-dji:); is it a DJI still, and whole?");
  auto tag = [&](const std::string& t) { return xmp_text(xmp, "Xmp.drone-dji." + t); };
  auto need = [&](const std::string& t, std::initializer_list<std::string> alternatives = {}) {
    std::string text = tag(t);
    for (const auto& alt : alternatives)
      if (text.empty()) text = tag(alt);
    if (text.empty()) throw InputError(name + ": XMP drone-dji:" + t + " is missing");
    const auto v = number(text);
    if (!v)
      throw InputError(name + ": XMP drone-dji:" + t + " = '" + text.substr(0, 40) + "' is not a number");
    return *v;
  };
  s.make = exif_text(exif, "Exif.Image.Make");
  if (s.make.empty()) s.make = xmp_text(xmp, "Xmp.tiff.Make");
  s.model = exif_text(exif, "Exif.Image.Model");
  if (s.model.empty()) s.model = xmp_text(xmp, "Xmp.tiff.Model");
  s.image_source = tag("ImageSource");
  s.width_px = image->pixelWidth();
  s.height_px = image->pixelHeight();
  s.lat_deg = need("GpsLatitude");
  s.lon_deg = need("GpsLongitude", {"GpsLongtitude"});  // DJI's misspelling on some models
  if (std::abs(s.lat_deg) > 90 || std::abs(s.lon_deg) > 180)
    throw InputError(name + ": XMP position " + geo::format_number(s.lat_deg) + ", " +
                     geo::format_number(s.lon_deg) + " is not a WGS84 latitude/longitude");
  // The range every other reader of a height holds it to (geo::validate_geodetic).
  auto height = [&](const std::string& t) {
    const double v = need(t);
    if (!(v >= -1000 && v <= 20000))
      throw InputError(name + ": XMP drone-dji:" + t + " = " + geo::format_number(v) +
                       " m is outside [-1000, 20000]");
    return v;
  };
  s.absolute_alt_m = height("AbsoluteAltitude");
  s.relative_alt_m = height("RelativeAltitude");
  s.gimbal = {geo::deg_to_rad(need("GimbalRollDegree")), geo::deg_to_rad(need("GimbalPitchDegree")),
              geo::deg_to_rad(need("GimbalYawDegree"))};
  s.flight = {geo::deg_to_rad(need("FlightRollDegree")), geo::deg_to_rad(need("FlightPitchDegree")),
              geo::deg_to_rad(need("FlightYawDegree"))};
  try {
    geo::validate_gimbal(s.gimbal, name + ": XMP drone-dji:Gimbal");
    geo::validate_attitude(s.flight, name + ": XMP drone-dji:Flight");
  } catch (const InputError& e) {
    throw InputError(e.what());
  }
  // The capture time: XMP's (with its zone), else EXIF's (local time). A time that is written but
  // does not read is refused rather than replaced by the other (an hour off in another zone).
  s.capture_time_text = xmp_text(xmp, "Xmp.xmp.CreateDate");
  std::optional<double> t;
  if (!s.capture_time_text.empty()) {
    t = parse_time(s.capture_time_text, "");
    s.time_source = "xmp";
    // A date alone (some DJI cameras) is no time: then EXIF's.
    if (!t && s.capture_time_text.find(':') != std::string::npos)
      throw InputError(name + ": XMP xmp:CreateDate = '" + s.capture_time_text.substr(0, 40) + "' is not a time");
  }
  if (!t) {
    s.capture_time_text = exif_text(exif, "Exif.Photo.DateTimeOriginal");
    s.time_source = "exif";
    if (!s.capture_time_text.empty()) {
      t = parse_time(s.capture_time_text, exif_text(exif, "Exif.Photo.SubSecTimeOriginal"));
      if (!t) throw InputError(name + ": EXIF DateTimeOriginal = '" + s.capture_time_text.substr(0, 40) + "' is not a time");
    }
  }
  if (t) s.capture_time_s = *t;  // a lone still needs none; a flight of them does (read_dji_folder)
  s.focal_length_mm = exif_number(exif, "Exif.Photo.FocalLength").value_or(NAN);
  s.focal_35mm_mm = exif_number(exif, "Exif.Photo.FocalLengthIn35mmFilm").value_or(NAN);
  if (const auto res = exif_number(exif, "Exif.Photo.FocalPlaneXResolution")) {
    const auto unit = exif_number(exif, "Exif.Photo.FocalPlaneResolutionUnit").value_or(2);  // 2 inch, 3 cm, 4 mm
    const double per_mm = unit == 3 ? 10.0 : unit == 4 ? 1.0 : 25.4;
    s.focal_plane_px_per_mm = *res / per_mm;
  }
  if (const auto d = number(tag("LRFTargetDistance"))) s.lrf_distance_m = *d;
  if (const auto v = number(tag("LRFTargetLat"))) s.lrf_lat_deg = *v;
  if (const auto v = number(tag("LRFTargetLon"))) s.lrf_lon_deg = *v;
  if (const auto v = number(tag("LRFTargetAbsAlt"))) s.lrf_abs_alt_m = *v;
  return s;
}

ExifCamera camera_from_exif(const DjiStill& s) {
  if (s.width_px <= 0 || s.height_px <= 0) throw InputError(s.file.string() + ": image size unknown");
  const double w = s.width_px, h = s.height_px;
  double f_px = NAN;
  char how[200];
  if (s.focal_35mm_mm > 0) {
    // The 35 mm equivalent is defined over the diagonal of a 36 x 24 mm frame.
    f_px = s.focal_35mm_mm / std::hypot(36.0, 24.0) * std::hypot(w, h);
    std::snprintf(how, sizeof how, "EXIF: 35 mm equivalent focal length %.1f mm -> fx = fy = %.1f px, no distortion",
                  s.focal_35mm_mm, f_px);
  } else if (s.focal_length_mm > 0 && s.focal_plane_px_per_mm > 0) {
    f_px = s.focal_length_mm * s.focal_plane_px_per_mm;
    std::snprintf(how, sizeof how, "EXIF: focal length %.2f mm at %.1f px/mm -> fx = fy = %.1f px, no distortion",
                  s.focal_length_mm, s.focal_plane_px_per_mm, f_px);
  } else {
    throw InputError(s.file.string() + ": EXIF gives neither FocalLengthIn35mmFilm nor FocalLength with "
                                       "FocalPlaneXResolution; give the camera's calibration YAML");
  }
  geo::CameraIntrinsics k;
  k.width_px = s.width_px;
  k.height_px = s.height_px;
  k.fx_px = k.fy_px = f_px;
  k.cx_px = 0.5 * (w - 1);
  k.cy_px = 0.5 * (h - 1);
  return {geo::Camera(k), how};
}

Flight read_dji_folder(const fs::path& dir, const ReadOptions& options) {
  const std::string name = dir.string();
  std::map<std::string, std::map<char, fs::path>> captures;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    if (const auto n = dji_name(e.path())) captures[n->first][n->second] = e.path();
  }
  if (ec) throw InputError(name + ": cannot list the folder (" + ec.message() + ")");
  Flight f;
  f.path = fs::absolute(dir);
  f.kind = "dji-stills";
  f.vehicle_id = options.vehicle_id.empty() ? "uav1" : options.vehicle_id;
  f.pointing = Pointing::gimbal_world;
  if (options.datum) f.datum = *options.datum;

  struct Pair {
    fs::path thermal, colour;
  };
  std::vector<Pair> pairs;
  for (const auto& [key, roles] : captures) {
    Pair p;
    for (const char r : {'T', 'R'})
      if (p.thermal.empty() && roles.count(r)) p.thermal = roles.at(r);
    for (const char r : {'W', 'Z', 'V'})
      if (p.colour.empty() && roles.count(r)) p.colour = roles.at(r);
    if (!p.thermal.empty()) pairs.push_back(p);
  }
  if (pairs.empty())
    throw InputError(name + ": no DJI thermal still (DJI_..._T.JPG or _R.JPG) and no flight.json: not a flight");

  // Metadata of every still first, so the frames can be put in capture order.
  struct Read {
    Pair pair;
    std::optional<DjiStill> thermal, colour;
    std::string problem;
  };
  std::vector<Read> reads;
  for (const Pair& p : pairs) {
    Read r{p, std::nullopt, std::nullopt, ""};
    try {
      r.thermal = read_dji_still(p.thermal);
      if (!std::isfinite(r.thermal->capture_time_s)) {
        r.problem = "no time: " + p.thermal.string() + ": no capture time (XMP xmp:CreateDate or EXIF DateTimeOriginal)";
        r.thermal.reset();
      }
    } catch (const InputError& e) {
      r.problem = std::string("no pose: ") + e.what();
    }
    // The pose is the thermal still's; the colour still's tags only serve its camera's EXIF.
    try {
      if (!p.colour.empty()) r.colour = read_dji_still(p.colour);
    } catch (const InputError&) {
    }
    reads.push_back(std::move(r));
  }
  const auto first = std::find_if(reads.begin(), reads.end(), [](const Read& r) { return r.thermal.has_value(); });
  if (first == reads.end()) throw InputError(name + ": no thermal still has a usable pose; first: " + reads.front().problem);
  std::stable_sort(reads.begin(), reads.end(), [](const Read& a, const Read& b) {
    const double ta = a.thermal ? a.thermal->capture_time_s : INFINITY, tb = b.thermal ? b.thermal->capture_time_s : INFINITY;
    return ta < tb;
  });
  const DjiStill& head = *std::find_if(reads.begin(), reads.end(), [](const Read& r) { return r.thermal.has_value(); })->thermal;
  // One flight is one camera: stills of another (a folder of two drones' pictures) would be
  // posed with the wrong intrinsics; and one clock (XMP's zoned times, or EXIF's local ones).
  for (Read& r : reads) {
    if (!r.thermal) continue;
    if (r.thermal->model != head.model || r.thermal->width_px != head.width_px || r.thermal->height_px != head.height_px)
      throw InputError(name + ": stills of two thermal cameras (" + head.model + " " + std::to_string(head.width_px) + "x" +
                       std::to_string(head.height_px) + ", " + r.thermal->model + " " + std::to_string(r.thermal->width_px) +
                       "x" + std::to_string(r.thermal->height_px) + " in " + r.pair.thermal.filename().string() +
                       "): one folder per camera");
    if (r.thermal->time_source != head.time_source) {
      r.problem = "no time: " + r.pair.thermal.string() + ": its capture time is from " + r.thermal->time_source +
                  ", the flight's from " + head.time_source;
      r.thermal.reset();
    }
  }

  // Cameras: the calibrations given, else EXIF (and the report says so).
  auto camera_of = [&](const fs::path& yaml, const DjiStill& still, const char* role) {
    CameraSource c;
    if (!yaml.empty()) {
      c.camera = geo::Camera::load_yaml(yaml);
      c.calibration = fs::absolute(yaml);
      c.intrinsics_from = "calibration " + c.calibration.string();
    } else {
      ExifCamera e = camera_from_exif(still);
      c.camera = e.camera;
      c.intrinsics_from = e.how;
      f.notes.push_back(std::string(role) + " camera " + still.model + ": no calibration given, intrinsics from " + e.how);
    }
    return c;
  };
  f.thermal_camera = camera_of(options.thermal_camera, head, "thermal");
  const auto with_colour = std::find_if(reads.begin(), reads.end(), [](const Read& r) { return r.colour.has_value(); });
  if (with_colour != reads.end()) f.colour_camera = camera_of(options.colour_camera, *with_colour->colour, "colour");

  // Encoding: DJI writes the thermal JPEG in the chosen palette; white-hot comes out grey.
  // From the first still whose image is whole (a JPEG cut short is grey where it was cut).
  const auto whole = std::find_if(reads.begin(), reads.end(), [](const Read& r) {
    return r.thermal && !geo::jpeg_cut_short(r.thermal->file);
  });
  if (whole == reads.end()) throw InputError(name + ": no thermal still is a whole JPEG (each is cut short)");
  const cv::Mat probe = cv::imread(whole->thermal->file.string(), cv::IMREAD_COLOR);
  if (probe.empty()) throw InputError(whole->thermal->file.string() + ": cannot decode the image");
  std::vector<cv::Mat> ch;
  cv::split(probe, ch);
  const bool grey = cv::norm(ch[0], ch[1], cv::NORM_INF) <= 2 && cv::norm(ch[1], ch[2], cv::NORM_INF) <= 2;
  f.thermal.encoding = options.thermal_encoding.value_or(grey ? ThermalEncoding::gray8 : ThermalEncoding::palette);
  f.thermal.palette = options.palette.empty() ? "auto" : options.palette;
  f.thermal.mask = options.mask.empty() ? "auto" : options.mask == "none" ? "" : options.mask;

  // The take-off ground every still states (AbsoluteAltitude - RelativeAltitude): their median, so
  // that one still's wrong tag does not move the ground under the whole flight.
  std::vector<std::pair<double, const DjiStill*>> stated;
  for (const Read& r : reads)
    if (r.thermal) stated.emplace_back(r.thermal->absolute_alt_m - r.thermal->relative_alt_m, &*r.thermal);
  std::sort(stated.begin(), stated.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const auto& [take_off_m, middle] = stated[(stated.size() - 1) / 2];
  if (!options.ground_alt_m && !(take_off_m >= geo::kLowestGround_m && take_off_m <= geo::kHighestGround_m))
    throw InputError(
        middle->file.string() + ": the take-off ground, AbsoluteAltitude " +
        geo::format_number(middle->absolute_alt_m) + " - RelativeAltitude " +
        geo::format_number(middle->relative_alt_m) + " = " + geo::format_number(take_off_m) +
        " m (the median of the stills), is outside [" + geo::format_number(geo::kLowestGround_m) + ", " +
        geo::format_number(geo::kHighestGround_m) + "] m: give the ground's height (--ground-alt)");
  f.ground_alt_m = f.datum.to_ellipsoid_m(options.ground_alt_m.value_or(take_off_m));
  f.notes.push_back(
      "DJI AbsoluteAltitude read as " +
      std::string(f.datum.kind == geo::VerticalDatum::Kind::ellipsoid ? "height above the ellipsoid"
                                                                      : "orthometric height") +
      "; the take-off ground (AbsoluteAltitude - RelativeAltitude, the median of " +
      std::to_string(stated.size()) + " stills: " + geo::format_number(std::round(take_off_m * 100) / 100) +
      " m) is the flat ground");
  constexpr double kTakeOffSpread_m = 10.0;  // a barometer drifts metres in a flight, not tens
  std::size_t off = 0;
  const DjiStill* first_off = nullptr;
  for (const Read& r : reads)
    if (r.thermal &&
        std::abs(r.thermal->absolute_alt_m - r.thermal->relative_alt_m - take_off_m) > kTakeOffSpread_m)
      ++off, first_off = first_off ? first_off : &*r.thermal;
  if (off > 0)
    f.notes.push_back(
        std::to_string(off) + " of " + std::to_string(stated.size()) +
        " stills state a take-off ground more than " + geo::format_number(kTakeOffSpread_m) +
        " m from it (first " + first_off->file.filename().string() + ": " +
        geo::format_number(std::round((first_off->absolute_alt_m - first_off->relative_alt_m) * 100) / 100) +
        " m): a wrong AbsoluteAltitude or RelativeAltitude there");
  char start[64];
  const std::time_t t0 = static_cast<std::time_t>(std::floor(head.capture_time_s));
  std::strftime(start, sizeof start, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t0));
  f.start_utc = start;

  for (const Read& r : reads) {
    FrameRecord rec;
    rec.thermal_file = fs::absolute(r.pair.thermal);
    if (!r.pair.colour.empty()) rec.colour_file = fs::absolute(r.pair.colour);
    rec.source = r.pair.thermal.filename().string();
    if (!r.thermal) {
      rec.problem = r.problem;
    } else {
      const DjiStill& s = *r.thermal;
      rec.t_s = s.capture_time_s - head.capture_time_s;
      rec.position = {s.lat_deg, s.lon_deg, f.datum.to_ellipsoid_m(s.absolute_alt_m)};
      rec.vehicle = s.flight;
      rec.gimbal = s.gimbal;
    }
    f.frames.push_back(rec);
  }
  mark_times_out_of_order(f.frames, "capture time");
  mark_position_jumps(f.frames);
  return f;
}

}  // namespace sar::flight
