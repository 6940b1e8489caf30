# sar::executive: the `sar` binary's subcommands, the mission runner and the plugin host.
add_library(sar_executive
  src/command_line.cpp
  src/cot_sender.cpp
  src/db_command.cpp
  src/detect_command.cpp
  src/fleet_run.cpp
  src/geo_command.cpp
  src/mission.cpp
  src/mission_command.cpp
  src/mission_run.cpp
  src/plan_command.cpp
  src/plugin_host.cpp
  src/vehicle_run.cpp
)
add_library(sar::executive ALIAS sar_executive)
target_include_directories(sar_executive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_executive
  PUBLIC sar::geo sar::db sar::fleet sar::flight sar::planning sar::report sar::plugins CLI11::CLI11
  PRIVATE sar_build_flags nlohmann_json::nlohmann_json opencv_imgproc ${CMAKE_DL_LIBS})
# The plugins are built with the binary that loads them.
add_dependencies(sar_executive body_detector sim_platform replay)

# The ground binary: the executive and the measurement tools.
add_executable(sar src/main.cpp)
target_link_libraries(sar PRIVATE sar::executive sar::tools sar_build_flags)
# The onboard binary: the executive alone (neither sim/ nor tools/).
add_executable(sar-onboard src/onboard_main.cpp)
target_link_libraries(sar-onboard PRIVATE sar::executive sar_build_flags)
