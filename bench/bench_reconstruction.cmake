# bench_reconstruction: the multi-view 2D index (build, memory, 256-NN) of the synthetic
# default at 30 Hz x 360 views against FLANN, FAISS (flat L2) and a plain scan on the same
# entries, and the online Reconstructor's frames per second.
find_package(faiss QUIET)
find_package(OpenMP QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(QM_LZ4 QUIET liblz4)
endif()
find_path(QM_FLANN_INCLUDE flann/flann.hpp)
find_library(QM_FLANN_CPP flann_cpp)
if(faiss_FOUND AND OpenMP_CXX_FOUND AND QM_FLANN_INCLUDE AND QM_FLANN_CPP)
  quadmotion_bench(bench_reconstruction ${CMAKE_CURRENT_LIST_DIR}/bench_reconstruction.cpp
    LIBS faiss OpenMP::OpenMP_CXX ${QM_FLANN_CPP} ${QM_LZ4_LIBRARIES})
  target_include_directories(bench_reconstruction PRIVATE ${QM_FLANN_INCLUDE})
  target_compile_options(bench_reconstruction PRIVATE -Wno-deprecated-declarations)
else()
  message(STATUS "bench_reconstruction: FAISS, OpenMP or FLANN missing; not built")
endif()
