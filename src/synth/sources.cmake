target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/generator.cpp
  ${CMAKE_CURRENT_LIST_DIR}/measure.cpp
  ${CMAKE_CURRENT_LIST_DIR}/database_writer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/video_motion.cpp)
