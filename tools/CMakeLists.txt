# sar::tools: `sar eval` and `sar bench`, measurement over the libraries (linked into the sar binary).
add_library(sar_tools
  src/bench_command.cpp
  src/bench_db.cpp
  src/bench_fleet.cpp
  src/bench_plan.cpp
  src/bench_scene.cpp
  src/bench_sim.cpp
  src/eval_command.cpp
  src/mission_eval.cpp
  src/plan_scenarios.cpp
  src/thermal_eval.cpp
  src/thermal_train.cpp
)
add_library(sar::tools ALIAS sar_tools)
find_package(pugixml REQUIRED)  # Pascal VOC annotations
target_include_directories(sar_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_tools
  PUBLIC sar::detection sar::db sar::planning sar::report sar::sim CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags opencv_imgcodecs opencv_imgproc opencv_objdetect benchmark::benchmark pugixml)
# The shipped region model and its filters (data/models) are what `sar eval thermal` measures by default.
target_compile_definitions(sar_tools PRIVATE SAR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
