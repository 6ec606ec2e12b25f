quadmotion_test(video)
quadmotion_test(video_2d)
