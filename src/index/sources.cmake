target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/knn_index.cpp)
