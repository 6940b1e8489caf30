sar_add_test(sim_tests LABEL sim
  SOURCES cascade_test.cpp pedestrians_test.cpp render_test.cpp sensors_test.cpp vehicle_test.cpp world_test.cpp
  LIBS sar::sim sar::detection nlohmann_json::nlohmann_json opencv_imgproc)
