quadmotion_test(motion)
