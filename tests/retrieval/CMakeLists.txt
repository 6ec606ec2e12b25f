quadmotion_test(lng_test lng_test.cpp)
quadmotion_test(test_cycles cycles_test.cpp)
quadmotion_test(search_cli_test search_cli_test.cpp)
quadmotion_test(test_evaluation evaluation_test.cpp)
