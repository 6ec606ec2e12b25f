quadmotion_test(test_core motion_test.cpp)
