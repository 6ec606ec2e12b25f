# Cameras and calibration (include/quadmotion/camera.hpp).
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/pinhole.cpp)
