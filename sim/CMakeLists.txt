# sar::sim: the simulated world (so far: world files and real human appearance from vtest.avi).
add_library(sar_sim
  src/pedestrians.cpp
  src/render.cpp
  src/sensors.cpp
  src/vehicle.cpp
  src/world.cpp
)
add_library(sar::sim ALIAS sar_sim)
target_include_directories(sar_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(sar_sim PRIVATE SAR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(sar_sim
  PUBLIC sar::geo opencv_core nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags opencv_imgproc opencv_videoio opencv_objdetect)
