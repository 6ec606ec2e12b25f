# Multi-view index, 2D input and recognition from 2D (recon-index).
quadmotion_test(test_views ${CMAKE_CURRENT_LIST_DIR}/test_views.cpp)
quadmotion_test(test_multiview_index ${CMAKE_CURRENT_LIST_DIR}/test_multiview_index.cpp)
quadmotion_test(test_input2d ${CMAKE_CURRENT_LIST_DIR}/test_input2d.cpp)
quadmotion_test(test_recognition2d ${CMAKE_CURRENT_LIST_DIR}/test_recognition2d.cpp)
quadmotion_test(test_reconstruction_cli ${CMAKE_CURRENT_LIST_DIR}/test_reconstruction_cli.cpp)
quadmotion_test(test_recognize2d ${CMAKE_CURRENT_LIST_DIR}/test_recognize2d.cpp)
