quadmotion_test(database)
quadmotion_test(import)
