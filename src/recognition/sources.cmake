target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/recognizer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/evaluation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/figures.cpp
  ${CMAKE_CURRENT_LIST_DIR}/stream.cpp
  ${CMAKE_CURRENT_LIST_DIR}/segments.cpp)
