quadmotion_test(calibrate)
quadmotion_test(pinhole)
