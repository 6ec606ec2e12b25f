# Reader/writer tests: real files, round trips and mutated input.
quadmotion_test(test_io_c3d_test c3d_test.cpp)
quadmotion_test(test_io_c3d_mutation_test c3d_mutation_test.cpp)
quadmotion_test(test_io_bvh_test bvh_test.cpp)
quadmotion_test(test_io_bvh_mutation_test bvh_mutation_test.cpp)
quadmotion_test(test_io_text_test text_test.cpp)
quadmotion_test(test_io_keypoints2d_test keypoints2d_test.cpp)
quadmotion_test(test_io_io_test io_test.cpp)
quadmotion_test(test_io_rates_test rates_test.cpp)
