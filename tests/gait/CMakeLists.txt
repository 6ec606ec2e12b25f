quadmotion_test(gait)
