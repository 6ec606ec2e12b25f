# Video input: synthetic marker videos, detection, tracking, key-frame labelling
# (include/quadmotion/video.hpp). OpenCV is linked privately: no OpenCV type is public.
find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d video videoio imgcodecs)
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/render.cpp
  ${CMAKE_CURRENT_LIST_DIR}/detect.cpp
  ${CMAKE_CURRENT_LIST_DIR}/track.cpp
  ${CMAKE_CURRENT_LIST_DIR}/tracker.cpp
  ${CMAKE_CURRENT_LIST_DIR}/labelling.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scoring.cpp)
target_include_directories(quadmotion SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(quadmotion PRIVATE ${OpenCV_LIBS})
