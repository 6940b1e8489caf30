# sar::detection: thermal candidates, geolocation, colour classification (and, with db/, the
# saliency map rules).
add_library(sar_detection
  src/classifier.cpp
  src/detector.cpp
  src/region_model.cpp
  src/saliency.cpp
  src/thermal.cpp
  src/view.cpp
)
add_library(sar::detection ALIAS sar_detection)
target_include_directories(sar_detection PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sar_detection
  PUBLIC sar::geo sar::db opencv_core opencv_imgproc nlohmann_json::nlohmann_json
  PRIVATE sar_build_flags opencv_objdetect xgboost::xgboost)
