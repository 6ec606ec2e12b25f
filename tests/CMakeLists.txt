find_package(GTest REQUIRED)
include(GoogleTest)

# One convention for every test: tests/<module>/<name>_test.cpp is one GoogleTest binary
# named <module>_<name>_test. quadmotion_test(<name> [extra sources...]) in tests/<module>/
# builds it, links the library, passes the shared data folder (tests skip with a message
# when it is absent) and the CLI's path, and registers the tests with CTest.
function(quadmotion_test name)
  get_filename_component(module ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  set(target ${module}_${name}_test)
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.cpp ${ARGN})
  target_link_libraries(${target} PRIVATE quadmotion::quadmotion GTest::gtest GTest::gtest_main
                                          nlohmann_json::nlohmann_json fmt::fmt)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(${target} PRIVATE ${QUADMOTION_WARNINGS})
  target_compile_definitions(${target} PRIVATE
    QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}"
    QUADMOTION_CLI="$<TARGET_FILE:quadmotion_cli>"
    QUADMOTION_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${target} quadmotion_cli)
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endfunction()

foreach(module core io prepare db features index retrieval recognition camera reconstruction eval video synth report gait cli server web)
  add_subdirectory(${module})
endforeach()
# The installed package, used from an outside project (tests/install/).
add_subdirectory(install)
