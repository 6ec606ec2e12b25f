# `cmake --install` (and `make install PREFIX=...`): the static library, the public headers, the
# CLI and a CMake package, so that an outside project does
#   find_package(quadmotion 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE quadmotion::quadmotion)
# The Python module installs itself (python/CMakeLists.txt, component `python`).
include(CMakePackageConfigHelpers)

set(QUADMOTION_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/quadmotion)

# A sanitized static library needs the sanitizer runtime in every program that links it.
if(QUADMOTION_SANITIZE)
  target_link_options(quadmotion INTERFACE -fsanitize=address,undefined)
endif()

# Component `devel`: what an outside C++ project needs (`cmake --install build --component devel`).
install(TARGETS quadmotion EXPORT quadmotionTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/quadmotion
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT devel FILES_MATCHING PATTERN "*.hpp")
install(EXPORT quadmotionTargets NAMESPACE quadmotion:: DESTINATION ${QUADMOTION_CMAKE_DIR} COMPONENT devel)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/quadmotionConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/quadmotionConfig.cmake INSTALL_DESTINATION ${QUADMOTION_CMAKE_DIR})
# 0.x: a minor version may break the API, so only the same minor version is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/quadmotionConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/quadmotionConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/quadmotionConfigVersion.cmake
  DESTINATION ${QUADMOTION_CMAKE_DIR} COMPONENT devel)
