cmake_minimum_required(VERSION 3.25)
project(quadmotion VERSION 0.1.0 LANGUAGES C CXX)
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ccache, when installed, makes rebuilds and several checkouts of one tree cheap.
find_program(QUADMOTION_CCACHE ccache)
if(QUADMOTION_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${QUADMOTION_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${QUADMOTION_CCACHE})
endif()

option(QUADMOTION_BUILD_TESTS "Build the GoogleTest suite" ON)
option(QUADMOTION_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(QUADMOTION_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(QUADMOTION_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(QUADMOTION_WERROR "Make every warning an error (CI turns it on)" OFF)

# The warnings of the library, CLI, server, tests, benchmarks, examples and fuzz targets (each
# adds them with target_compile_options(... PRIVATE ${QUADMOTION_WARNINGS})). Third-party
# headers come in as system headers, so they do not count.
# Two of -Wextra's and -Wall's are off: -Wmissing-field-initializers, because a designated
# initializer that leaves members at their defaults is how options and test records are
# written here; and GCC 12's -Wrestrict, whose false positives on std::string concatenation
# at -O3 (GCC bug 105651) come from libstdc++'s char_traits, not from this code.
set(QUADMOTION_WARNINGS -Wall -Wextra -Wshadow -Wno-missing-field-initializers)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND QUADMOTION_WARNINGS -Wno-restrict)
endif()
if(QUADMOTION_WERROR)
  list(APPEND QUADMOTION_WARNINGS -Werror)
endif()

if(QUADMOTION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Fuzzing: the whole library gets coverage and sanitizer instrumentation, so libFuzzer has
# feedback from the readers and out-of-bounds reads are caught; the fuzz executables add
# the libFuzzer main (fuzz/CMakeLists.txt).
if(QUADMOTION_BUILD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)

# Path of the shared real data beside the checkout (tests skip when it is absent).
set(QUADMOTION_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real data folder")

# ---- the core library: one target, sources listed per module ----
add_library(quadmotion)
add_library(quadmotion::quadmotion ALIAS quadmotion)
target_include_directories(quadmotion PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Eigen is PRIVATE: no public header includes it (the public headers are free of third-party
# types); src/reconstruction and src/camera use it inside.
target_link_libraries(quadmotion
  PRIVATE Eigen3::Eigen SQLite::SQLite3 nlohmann_json::nlohmann_json fmt::fmt nanoflann::nanoflann Threads::Threads)
target_compile_options(quadmotion PRIVATE ${QUADMOTION_WARNINGS})
# Position-independent, so that the Python extension module (a shared object) can link it.
set_target_properties(quadmotion PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Each module lists its sources in src/<module>/sources.cmake; a missing list breaks the build.
foreach(module core util io prepare db features index retrieval recognition camera reconstruction video synth report eval gait)
  include(${CMAKE_CURRENT_SOURCE_DIR}/src/${module}/sources.cmake)
endforeach()

# ---- the installed package: library, headers, quadmotionConfig.cmake (cmake/install.cmake) ----
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/install.cmake)

# ---- the CLI ----
add_subdirectory(apps/quadmotion)


if(QUADMOTION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# After enable_testing(): the examples run as CTest tests.
option(QUADMOTION_BUILD_EXAMPLES "Build the example programs" ON)
if(QUADMOTION_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
# ---- the Python module (pybind11) and quadmotion.dask; its pytest suite runs under CTest ----
option(QUADMOTION_BUILD_PYTHON "Build the Python module (needs python3-dev, python3-pybind11, python3-numpy)" ON)
if(QUADMOTION_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(QUADMOTION_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(QUADMOTION_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
