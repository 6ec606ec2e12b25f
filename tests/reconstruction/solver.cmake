# Tests of the reconstructor and its evaluation (owner: recon-solver).
quadmotion_test(test_reconstructor ${CMAKE_CURRENT_LIST_DIR}/test_reconstructor.cpp)
quadmotion_test(test_reconstruction_eval ${CMAKE_CURRENT_LIST_DIR}/test_reconstruction_eval.cpp)
