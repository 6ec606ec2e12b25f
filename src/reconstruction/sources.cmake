# Reconstruction from 2D and recognition from 2D: views, the multi-view index, 2D input, the
# 2D recogniser and the reconstructor. Ceres is linked privately.
find_package(Ceres REQUIRED)
target_link_libraries(quadmotion PRIVATE Ceres::ceres)
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/views.cpp
  ${CMAKE_CURRENT_LIST_DIR}/multiview_index.cpp
  ${CMAKE_CURRENT_LIST_DIR}/input2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognize2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/reconstructor.cpp
  ${CMAKE_CURRENT_LIST_DIR}/result.cpp
  ${CMAKE_CURRENT_LIST_DIR}/world.cpp)
