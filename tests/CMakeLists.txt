find_package(GTest REQUIRED)
include(GoogleTest)

# quadmotion_test(NAME SOURCES...): one GoogleTest binary linked to the library, with the
# shared data folder passed in (tests skip with a message when it is absent).
function(quadmotion_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE quadmotion::quadmotion GTest::gtest GTest::gtest_main
                                        nlohmann_json::nlohmann_json fmt::fmt)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE
    QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}"
    QUADMOTION_CLI="$<TARGET_FILE:quadmotion_cli>"
    QUADMOTION_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${name} quadmotion_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endfunction()

foreach(module core util io prepare db features index retrieval recognition camera reconstruction video synth report cli server web)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
