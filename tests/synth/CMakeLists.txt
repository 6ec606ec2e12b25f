quadmotion_test(synth)
quadmotion_test(synth_db)
