target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/lng.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cycles.cpp)
