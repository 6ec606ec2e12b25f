# Gait measures per stride (include/quadmotion/gait.hpp), over the cycles detector.
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/gait.cpp
  ${CMAKE_CURRENT_LIST_DIR}/gait2d.cpp)
