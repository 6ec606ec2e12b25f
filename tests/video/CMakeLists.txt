quadmotion_test(test_video test_video.cpp)
quadmotion_test(test_video_2d test_video_2d.cpp)
