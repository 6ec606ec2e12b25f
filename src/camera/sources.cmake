# Cameras and calibration (include/quadmotion/camera.hpp). Ceres refines the calibration.
find_package(Ceres REQUIRED)
target_link_libraries(quadmotion PRIVATE Ceres::ceres)
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/pinhole.cpp
  ${CMAKE_CURRENT_LIST_DIR}/calibrate.cpp
  ${CMAKE_CURRENT_LIST_DIR}/correspondences.cpp
  ${CMAKE_CURRENT_LIST_DIR}/camera_file.cpp)
