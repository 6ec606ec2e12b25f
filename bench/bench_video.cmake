quadmotion_bench(bench_video ${CMAKE_CURRENT_LIST_DIR}/bench_video.cpp)
