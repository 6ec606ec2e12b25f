quadmotion_test(test_video test_video.cpp)
