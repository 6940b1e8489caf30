# sar::geo: geodesy, frames and rotations, camera models, ray/ground intersection, polygons.
# libyaml reads calibration files: OpenCV 4.6's YAML reader hangs on some malformed ones.
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
find_package(pugixml REQUIRED)  # KML, the polygons operators draw in Google Earth
add_library(sar_geo
  src/camera.cpp
  src/dem.cpp
  src/geodesy.cpp
  src/geojson.cpp
  src/ground.cpp
  src/polygon.cpp
  src/polygon_file.cpp
  src/projection.cpp
  src/rotation.cpp
)
add_library(sar::geo ALIAS sar_geo)
target_include_directories(sar_geo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Boost 1.74 geometry includes headers Boost itself marks deprecated; silence that note, not warnings.
target_compile_definitions(sar_geo PUBLIC BOOST_ALLOW_DEPRECATED_HEADERS)
target_link_libraries(sar_geo
  PUBLIC Eigen3::Eigen GeographicLib::GeographicLib Boost::headers nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags opencv_core opencv_calib3d GDAL::GDAL PkgConfig::YAML pugixml)
