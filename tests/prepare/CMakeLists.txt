# Marker sets, gap filling, resampling and the quality check: one binary.
quadmotion_test(test_prepare markerset_test.cpp gaps_test.cpp resample_test.cpp quality_test.cpp)
