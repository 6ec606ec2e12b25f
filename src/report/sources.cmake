target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/report.cpp
  ${CMAKE_CURRENT_LIST_DIR}/figures.cpp)
