# bench_index: quadmotion's kNN index against a plain scan, FLANN, FAISS (flat L2) and
# hnswlib, on the synthetic default at 30 Hz and on 1M / 10M synthetic frames (peers.cmake).
quadmotion_bench(bench_index ${CMAKE_CURRENT_LIST_DIR}/bench_index.cpp
  LIBS faiss OpenMP::OpenMP_CXX ${QM_FLANN_CPP} ${QM_LZ4_LIBRARIES})
target_include_directories(bench_index SYSTEM PRIVATE ${QM_FLANN_INCLUDE} ${QM_HNSWLIB_INCLUDE})
target_compile_options(bench_index PRIVATE -Wno-deprecated-declarations)
