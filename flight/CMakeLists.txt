# sar::flight: recorded flights (docs/flight-format.md) and the readers that turn real recordings
# (DJI stills with XMP, video with telemetry, false-colour thermal) into them.
add_library(sar_flight
  src/csv.cpp
  src/dji.cpp
  src/flight.cpp
  src/overlay.cpp
  src/palette.cpp
  src/recorder.cpp
  src/source.cpp
  src/video.cpp
)
add_library(sar::flight ALIAS sar_flight)
target_include_directories(sar_flight PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_flight
  PUBLIC sar::geo opencv_core opencv_videoio nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags opencv_imgcodecs opencv_imgproc exiv2lib)
