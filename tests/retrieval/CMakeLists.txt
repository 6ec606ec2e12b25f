quadmotion_test(cycles)
quadmotion_test(lng)
quadmotion_test(search)
