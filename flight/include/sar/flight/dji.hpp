// DJI enterprise stills as the drone wrote them: the pose in the XMP (`drone-dji:` namespace, read
// with Exiv2), the camera in EXIF, thermal and colour stills paired by DJI's file naming.
#pragma once

#include <sar/flight/flight.hpp>

#include <filesystem>
#include <optional>
#include <string>

namespace sar::flight {

/// What one DJI still says about itself.
struct DjiStill {
  std::filesystem::path file;
  std::string make, model, image_source;  ///< tiff:Make, tiff:Model, drone-dji:ImageSource
  int width_px = 0, height_px = 0;        ///< EXIF PixelX/YDimension (or the image's own)
  double lat_deg = NAN, lon_deg = NAN;    ///< GpsLatitude, GpsLongitude (or DJI's GpsLongtitude)
  double absolute_alt_m = NAN;            ///< AbsoluteAltitude (the drone's datum)
  double relative_alt_m = NAN;            ///< RelativeAltitude: above the take-off point
  geo::Attitude flight;                   ///< Flight{Roll,Pitch,Yaw}Degree
  geo::GimbalAttitude gimbal;             ///< Gimbal{Roll,Pitch,Yaw}Degree, world frame
  double capture_time_s = NAN;            ///< seconds since 1970 (UTC when the file says its zone); NaN: none
  std::string capture_time_text;          ///< as written
  std::string time_source;                ///< "xmp" (with its zone) or "exif" (local time)
  double focal_length_mm = NAN, focal_35mm_mm = NAN;  ///< EXIF FocalLength, FocalLengthIn35mmFilm
  double focal_plane_px_per_mm = NAN;     ///< EXIF FocalPlaneXResolution in pixels per millimetre
  // The laser rangefinder's target, when the camera has one.
  double lrf_distance_m = NAN, lrf_lat_deg = NAN, lrf_lon_deg = NAN, lrf_abs_alt_m = NAN;
};

/// Reads one still's metadata. sar::InputError names the file and the first missing or
/// malformed tag among those a pose needs (position, both altitudes, gimbal and flight angles).
/// A still without a capture time reads (capture_time_s NaN); a flight of stills needs one.
[[nodiscard]] DjiStill read_dji_still(const std::filesystem::path& file);

/// The thermal camera of a still from EXIF alone: the 35 mm equivalent focal length gives the
/// focal length in pixels over the image diagonal (43.27 mm); else the focal length and the focal
/// plane resolution; no distortion. The text says which, for the report. sar::InputError when
/// EXIF gives neither.
struct ExifCamera {
  geo::Camera camera;
  std::string how;
};
[[nodiscard]] ExifCamera camera_from_exif(const DjiStill& still);

/// A folder of DJI stills as one flight (gimbal in the world frame): the thermal stills (`_T`, or
/// `_R` as the H20N names them) paired with the wide (`_W`), else zoom (`_Z`) or visible (`_V`)
/// still of the same capture; in capture order. A still whose tags are missing becomes a frame
/// with its problem. sar::InputError when the folder holds no thermal still.
[[nodiscard]] Flight read_dji_folder(const std::filesystem::path& dir, const ReadOptions& options = {});

}  // namespace sar::flight
