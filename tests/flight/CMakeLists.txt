sar_add_test(flight_tests LABEL flight
  SOURCES
    dji_test.cpp
    flight_test.cpp
    overlay_test.cpp
    palette_test.cpp
    real_flights_test.cpp
    video_test.cpp
  LIBS sar::flight sar::geo nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc opencv_videoio exiv2lib)
