# Exact kNN: the KnnIndex facade (knn_index.cpp), the SIMD brute-force scan (scan.cpp) and
# quadmotion's kd-tree (kdtree.cpp), and the kd-tree over 16-bit codes with an exact re-rank
# (quantised.cpp), sharing scan.hpp / kdtree.hpp.
set(QUADMOTION_INDEX_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/knn_index.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scan.cpp
  ${CMAKE_CURRENT_LIST_DIR}/kdtree.cpp
  ${CMAKE_CURRENT_LIST_DIR}/quantised.cpp)
target_sources(quadmotion PRIVATE ${QUADMOTION_INDEX_SOURCES})
# Every file that computes distances must round exactly like squared_distance(): no fused
# multiply-add (AVX-512 has FMA and GCC contracts a*b+c by default).
set_source_files_properties(${QUADMOTION_INDEX_SOURCES} PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
