# Marker sets, gap filling, resampling and the quality check.
quadmotion_test(gaps)
quadmotion_test(markerset)
quadmotion_test(quality)
quadmotion_test(resample)
