quadmotion_bench(bench_synth ${CMAKE_CURRENT_LIST_DIR}/bench_synth.cpp)
