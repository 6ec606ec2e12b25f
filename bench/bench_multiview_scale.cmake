# bench_multiview_scale: the multi-view 2D index at database scale (memory per entry, peak
# memory, build time, a reconstruction and a 2D recognition); size and grid from QM_MV_*.
quadmotion_bench(bench_multiview_scale ${CMAKE_CURRENT_LIST_DIR}/bench_multiview_scale.cpp)
