quadmotion_test(cli)
quadmotion_test(recognizer)
quadmotion_test(segments)
