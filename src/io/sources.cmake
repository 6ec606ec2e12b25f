target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/c3d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/bvh.cpp
  ${CMAKE_CURRENT_LIST_DIR}/text.cpp
  ${CMAKE_CURRENT_LIST_DIR}/keypoints2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/track_sidecar.cpp)
