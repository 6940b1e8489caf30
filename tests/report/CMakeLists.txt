sar_add_test(report_tests LABEL report
  SOURCES map_picture_test.cpp
  LIBS sar::report sar::db sar::geo GDAL::GDAL opencv_imgcodecs opencv_core pugixml nlohmann_json::nlohmann_json)
