find_package(benchmark REQUIRED)

# quadmotion_bench(NAME SOURCES... [LIBS ...]): one Google Benchmark binary.
function(quadmotion_bench name)
  cmake_parse_arguments(QB "" "" "LIBS" ${ARGN})
  add_executable(${name} ${QB_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE quadmotion::quadmotion benchmark::benchmark ${QB_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}")
endfunction()

# Each benchmark's own file adds itself below (one include per bench_*.cmake).
file(GLOB QUADMOTION_BENCH_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${QUADMOTION_BENCH_FRAGMENTS})
  include(${fragment})
endforeach()
