target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/knn_index.cpp)
# The SIMD brute force must round exactly like squared_distance(): no fused multiply-add
# (AVX-512 has FMA and GCC contracts a*b+c by default).
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/knn_index.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
