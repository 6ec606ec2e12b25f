# Multi-view 2D index, 2D input and recognition from 2D (recon-index).
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/views.cpp
  ${CMAKE_CURRENT_LIST_DIR}/multiview_index.cpp
  ${CMAKE_CURRENT_LIST_DIR}/input2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognition2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognize2d.cpp)
