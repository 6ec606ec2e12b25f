# bench_reconstruction: the multi-view 2D index (build, memory, 256-NN) of the synthetic
# default at 30 Hz x 360 views against FLANN, FAISS (flat L2) and a plain scan on the same
# entries, and the online Reconstructor's frames per second (peers.cmake).
quadmotion_bench(bench_reconstruction ${CMAKE_CURRENT_LIST_DIR}/bench_reconstruction.cpp
  LIBS faiss OpenMP::OpenMP_CXX ${QM_FLANN_CPP} ${QM_LZ4_LIBRARIES})
target_include_directories(bench_reconstruction SYSTEM PRIVATE ${QM_FLANN_INCLUDE})
target_compile_options(bench_reconstruction PRIVATE -Wno-deprecated-declarations)
