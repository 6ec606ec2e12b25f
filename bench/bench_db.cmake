# Database throughput: add_trial streaming into one transaction, load(), trials().
quadmotion_bench(bench_db ${CMAKE_CURRENT_LIST_DIR}/bench_db.cpp)
