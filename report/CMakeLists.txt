# sar::report: what a run leaves for people in its output folder (pictures of the map and errors).
# Cairo draws the pictures (real fonts, PNG and SVG from one drawing); GDAL reads the orthophoto.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo cairo-svg cairo-png)
add_library(sar_report src/map_picture.cpp)
add_library(sar::report ALIAS sar_report)
target_include_directories(sar_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_report
  PUBLIC sar::db sar::geo
  PRIVATE sar_build_flags nlohmann_json::nlohmann_json PkgConfig::CAIRO GDAL::GDAL)
