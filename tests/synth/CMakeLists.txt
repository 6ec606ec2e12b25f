quadmotion_test(test_synth synth_test.cpp)
quadmotion_test(test_synth_db synth_db_test.cpp)
