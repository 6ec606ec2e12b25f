# The install test (tests/install/CMakeLists.txt): installs this build into a fresh prefix under
# the build folder, then configures, builds and runs tests/install/project against it. Any
# failing step fails the test with that step's output.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DCXX=... -DGENERATOR=... -P run.cmake
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR CXX GENERATOR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "install test: -D${v}= missing")
  endif()
endforeach()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install test: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "install test: ${what} ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

# The C++ package only (component devel); `make install` installs the CLI and Python module too.
run_step("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component devel)
foreach(f include/quadmotion/index.hpp lib/cmake/quadmotion/quadmotionConfig.cmake
          lib/cmake/quadmotion/quadmotionConfigVersion.cmake lib/cmake/quadmotion/quadmotionTargets.cmake)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install test: ${prefix}/${f} was not installed")
  endif()
endforeach()
run_step("configure the outside project" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/project
         -B ${WORK_DIR}/consumer -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release
         -DCMAKE_PREFIX_PATH=${prefix})
run_step("build the outside project" ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run_step("run the outside project" ${WORK_DIR}/consumer/consumer)
message(STATUS "${step_output}")
