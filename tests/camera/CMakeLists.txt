quadmotion_test(test_camera pinhole_test.cpp calibrate_test.cpp)
