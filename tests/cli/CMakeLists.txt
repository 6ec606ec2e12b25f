# CLI tests run the real binary through run_cli (tests/test_support.hpp).
foreach(t data_cli_test rates_cli_test convert_cli_test)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
    quadmotion_test(test_cli_${t} ${t}.cpp)
  endif()
endforeach()
