# install.find_package: `cmake --install` into <build>/install-test/prefix, then an outside
# project (tests/install/project) does find_package(quadmotion), links quadmotion::quadmotion
# and runs. Not a GoogleTest binary, so not quadmotion_test().
add_test(NAME install.find_package
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_BINARY_DIR}/install-test -DCXX=${CMAKE_CXX_COMPILER}
          "-DGENERATOR=${CMAKE_GENERATOR}" -P ${CMAKE_CURRENT_SOURCE_DIR}/run.cmake)
set_tests_properties(install.find_package PROPERTIES TIMEOUT 600)
