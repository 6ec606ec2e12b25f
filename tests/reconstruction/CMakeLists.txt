quadmotion_test(cli)
quadmotion_test(input2d)
quadmotion_test(multiview_index)
quadmotion_test(recognize2d)
quadmotion_test(reconstructor)
quadmotion_test(views)
# The reference solver in this test uses Eigen directly (the library links it privately).
target_link_libraries(reconstruction_reconstructor_test PRIVATE Eigen3::Eigen)
quadmotion_test(neighbour_source)
