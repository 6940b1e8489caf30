# sar::fleet: the fleet over Cyclone DDS. The IDL types (compiled by idlc at build time) stay in here.
idlc_generate(TARGET sar_fleet_types FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/fleet_types.idl DEFAULT_EXTENSIBILITY final)
add_library(sar_fleet src/fleet.cpp src/map_sync.cpp)
add_library(sar::fleet ALIAS sar_fleet)
target_include_directories(sar_fleet PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_fleet
  PUBLIC sar::db
  PRIVATE sar_build_flags sar_fleet_types CycloneDDS::ddsc)
