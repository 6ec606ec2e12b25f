quadmotion_test(test_report report_test.cpp)
