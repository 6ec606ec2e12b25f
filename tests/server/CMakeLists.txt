# Not through quadmotion_test(): the API test does not run the CLI, so it does not wait for it.
add_executable(server_api_test api_test.cpp)
target_link_libraries(server_api_test PRIVATE quadmotion_server quadmotion::quadmotion PkgConfig::CPPHTTPLIB
                                              GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(server_api_test PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/src)
target_compile_options(server_api_test PRIVATE ${QUADMOTION_WARNINGS})
target_compile_definitions(server_api_test PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}"
                                                   QUADMOTION_CLI="" QUADMOTION_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(server_api_test DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)

# The load test: a program (not GoogleTest) that starts the real CLI and prints its table.
add_executable(server_load_test load_test.cpp)
target_link_libraries(server_load_test PRIVATE PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(server_load_test PRIVATE ${QUADMOTION_WARNINGS})
add_dependencies(server_load_test quadmotion_cli)
add_test(NAME server.load COMMAND server_load_test $<TARGET_FILE:quadmotion_cli>
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
# Latencies mean little beside another test on two cores.
set_tests_properties(server.load PROPERTIES RUN_SERIAL TRUE TIMEOUT 400)
