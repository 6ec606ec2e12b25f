target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/formats.cpp
  ${CMAKE_CURRENT_LIST_DIR}/c3d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/bvh.cpp
  ${CMAKE_CURRENT_LIST_DIR}/text.cpp
  ${CMAKE_CURRENT_LIST_DIR}/keypoints2d.cpp
  ${CMAKE_CURRENT_LIST_DIR}/track_sidecar.cpp)

target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/pickle.cpp
  ${CMAKE_CURRENT_LIST_DIR}/dlc_h5.cpp
  ${CMAKE_CURRENT_LIST_DIR}/convert.cpp)
# DeepLabCut .h5: libhdf5 (Debian libhdf5-dev, the serial build).
find_package(PkgConfig REQUIRED)
pkg_check_modules(QUADMOTION_HDF5 REQUIRED IMPORTED_TARGET hdf5-serial)
target_link_libraries(quadmotion PRIVATE PkgConfig::QUADMOTION_HDF5)
