sar_add_test(geo_tests LABEL geo
  SOURCES
    camera_test.cpp
    polygon_file_test.cpp
    dem_test.cpp
    geodesy_test.cpp
    json_node_test.cpp
    ground_test.cpp
    polygon_test.cpp
    projection_test.cpp
    real_frames_test.cpp
    rotation_test.cpp
  LIBS sar::geo nlohmann_json::nlohmann_json)
