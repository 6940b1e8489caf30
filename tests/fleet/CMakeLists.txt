# The fleet's DDS traffic, in one process, over loopback (each test its own partition).
sar_add_test(fleet_tests LABEL fleet
  SOURCES fleet_test.cpp
  LIBS sar::fleet sar::db)
