target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/methods.cpp
  ${CMAKE_CURRENT_LIST_DIR}/knn_voting.cpp
  ${CMAKE_CURRENT_LIST_DIR}/lng_voting.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognizer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/stream.cpp
  ${CMAKE_CURRENT_LIST_DIR}/segments.cpp)
