# bench_index_grid: kAuto against each own method over rows x k x dimension, the threaded
# knn_batch against the query loop, and the kd-tree build against nanoflann's.
quadmotion_bench(bench_index_grid ${CMAKE_CURRENT_LIST_DIR}/bench_index_grid.cpp)
