quadmotion_test(features)
