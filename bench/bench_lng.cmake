# bench_lng: LNG motion search (a 1 s query at 30 Hz, k = 256) over growing databases,
# and the windowed graph update that online recognition uses.
quadmotion_bench(bench_lng ${CMAKE_CURRENT_LIST_DIR}/bench_lng.cpp)
