# The peer libraries that bench_index and bench_reconstruction measure quadmotion against:
# FAISS (flat L2, with OpenMP), FLANN (with lz4) and hnswlib. REQUIRED: a missing peer stops the
# configure instead of dropping a benchmark (scripts/install-deps.sh installs all of them;
# -DQUADMOTION_BUILD_BENCH=OFF builds without the benchmarks).
find_package(faiss REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(QM_LZ4 REQUIRED liblz4)
find_path(QM_FLANN_INCLUDE flann/flann.hpp REQUIRED)
find_library(QM_FLANN_CPP flann_cpp REQUIRED)
find_path(QM_HNSWLIB_INCLUDE hnswlib/hnswlib.h REQUIRED)
