# Not through quadmotion_test(): the API test does not run the CLI, so it does not wait for it.
add_executable(test_server_api api_test.cpp)
target_link_libraries(test_server_api PRIVATE quadmotion_server quadmotion::quadmotion PkgConfig::CPPHTTPLIB
                                              GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(test_server_api PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/src)
target_compile_definitions(test_server_api PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}"
                                                   QUADMOTION_CLI="" QUADMOTION_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_server_api DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)

# The load test: a program (not GoogleTest) that starts the real CLI and prints its table.
add_executable(test_server_load load_test.cpp)
target_link_libraries(test_server_load PRIVATE PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(test_server_load quadmotion_cli)
add_test(NAME server.load COMMAND test_server_load $<TARGET_FILE:quadmotion_cli>
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
# Latencies mean little beside another test on two cores.
set_tests_properties(server.load PROPERTIES RUN_SERIAL TRUE TIMEOUT 400)
