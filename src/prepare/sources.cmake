target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/markerset.cpp
  ${CMAKE_CURRENT_LIST_DIR}/markersets_builtin.cpp
  ${CMAKE_CURRENT_LIST_DIR}/gaps.cpp
  ${CMAKE_CURRENT_LIST_DIR}/resample.cpp
  ${CMAKE_CURRENT_LIST_DIR}/resample_track.cpp
  ${CMAKE_CURRENT_LIST_DIR}/quality.cpp)
