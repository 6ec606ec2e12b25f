find_package(benchmark REQUIRED)

# quadmotion_bench(NAME SOURCES... [LIBS ...]): one Google Benchmark binary.
function(quadmotion_bench name)
  cmake_parse_arguments(QB "" "" "LIBS" ${ARGN})
  add_executable(${name} ${QB_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE quadmotion::quadmotion benchmark::benchmark ${QB_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(${name} PRIVATE ${QUADMOTION_WARNINGS})
  target_compile_definitions(${name} PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}")
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/peers.cmake)

# One fragment per benchmark binary (it finds its peers' packages and calls quadmotion_bench).
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_synth.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_index.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_index_grid.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_lng.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_db.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_recognition.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_reconstruction.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_multiview_scale.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/bench_video.cmake)

# Cross-validation of the recognition defaults (prints a table; not a timing benchmark).
add_executable(recognition_cv recognition_cv.cpp)
target_link_libraries(recognition_cv PRIVATE quadmotion::quadmotion)
target_compile_options(recognition_cv PRIVATE ${QUADMOTION_WARNINGS})
target_compile_definitions(recognition_cv PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}")
