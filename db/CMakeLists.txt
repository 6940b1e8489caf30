# sar::db: the onboard geographic database (SQLite + R*Tree). SQLite handles stay in here.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/schema.sql SAR_SCHEMA_SQL)
configure_file(src/schema.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/schema.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/schema.sql)

find_package(SQLite3 REQUIRED)
find_package(pugixml REQUIRED)  # GPX and Cursor on Target

add_library(sar_db
  src/database.cpp
  src/export.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/schema.cpp
)
add_library(sar::db ALIAS sar_db)
target_include_directories(sar_db PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sar_db
  PUBLIC sar::geo
  PRIVATE sar_build_flags SQLite::SQLite3 nlohmann_json::nlohmann_json pugixml)
