# libFuzzer targets, one per binary reader, seeded with the shared files:
#   make fuzz && ./build-fuzz/fuzz/fuzz_c3d ../shared/data/c3d -max_total_time=60
foreach(reader c3d bvh pickle)
  add_executable(fuzz_${reader} ${reader}_fuzz.cpp)
  target_link_libraries(fuzz_${reader} PRIVATE quadmotion::quadmotion)
  target_include_directories(fuzz_${reader} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# The JSON API's request parsing (apps/quadmotion/server), seeded with fuzz/serve_corpus.
if(TARGET quadmotion_server)
  add_executable(fuzz_serve serve_fuzz.cpp)
  target_link_libraries(fuzz_serve PRIVATE quadmotion_server quadmotion::quadmotion)
  target_compile_options(fuzz_serve PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_serve PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
