# sar::planning: scan patterns with a coverage guarantee and supply deliveries, paths by OMPL.
# OMPL's types stay inside this folder's .cpp files.
find_package(ompl REQUIRED)

add_library(sar_planning
  src/coverage.cpp
  src/decomposition.cpp
  src/delivery.cpp
  src/path_planner.cpp
  src/plan_files.cpp
  src/route.cpp
  src/scan.cpp
)
add_library(sar::planning ALIAS sar_planning)
target_include_directories(sar_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# OMPL's headers are not -Wpedantic clean; include them as system headers.
target_include_directories(sar_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
target_link_libraries(sar_planning
  PUBLIC sar::geo sar::db nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags ${OMPL_LIBRARIES} opencv_core opencv_imgproc)
