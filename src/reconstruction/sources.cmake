# Reconstruction from 2D and recognition from 2D (include/quadmotion/reconstruction.hpp).
# Two parts: the multi-view index, 2D input and 2D recognition (index.cmake) and the
# reconstructor and its evaluation (solver.cmake). Ceres is linked privately.
find_package(Ceres REQUIRED)
target_link_libraries(quadmotion PRIVATE Ceres::ceres)
include(${CMAKE_CURRENT_LIST_DIR}/index.cmake OPTIONAL)
include(${CMAKE_CURRENT_LIST_DIR}/solver.cmake OPTIONAL)
