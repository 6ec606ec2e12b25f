# bench_index: quadmotion's kNN index against a plain scan, FLANN, FAISS (flat L2) and
# hnswlib, on the synthetic default at 30 Hz and on 1M / 10M synthetic frames.
find_package(faiss QUIET)
find_package(OpenMP QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(QM_LZ4 QUIET liblz4)
endif()
find_path(QM_FLANN_INCLUDE flann/flann.hpp)
find_library(QM_FLANN_CPP flann_cpp)
find_path(QM_HNSWLIB_INCLUDE hnswlib/hnswlib.h)
if(faiss_FOUND AND OpenMP_CXX_FOUND AND QM_FLANN_INCLUDE AND QM_FLANN_CPP AND QM_HNSWLIB_INCLUDE)
  quadmotion_bench(bench_index ${CMAKE_CURRENT_LIST_DIR}/bench_index.cpp
    LIBS faiss OpenMP::OpenMP_CXX ${QM_FLANN_CPP} ${QM_LZ4_LIBRARIES})
  target_include_directories(bench_index PRIVATE ${QM_FLANN_INCLUDE} ${QM_HNSWLIB_INCLUDE})
  target_compile_options(bench_index PRIVATE -Wno-deprecated-declarations)
else()
  message(STATUS "bench_index: FAISS, OpenMP, FLANN or hnswlib missing; not built")
endif()
