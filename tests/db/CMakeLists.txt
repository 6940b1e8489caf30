find_package(SQLite3 REQUIRED)
# The tests craft files (old schemas, foreign files) with SQLite directly; the library keeps its
# handles to itself.
sar_add_test(db_tests LABEL db
  SOURCES
    crash_test.cpp
    database_test.cpp
    regions_test.cpp
  LIBS sar::db sar::detection SQLite::SQLite3 nlohmann_json::nlohmann_json pugixml)
