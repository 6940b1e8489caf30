# sar::report: what a run leaves for people in its output folder (pictures of the map and errors).
add_library(sar_report src/map_picture.cpp)
add_library(sar::report ALIAS sar_report)
target_include_directories(sar_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_report
  PUBLIC sar::db sar::geo
  PRIVATE sar_build_flags opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
