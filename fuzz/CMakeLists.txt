# libFuzzer targets, one per reader, seeded with the shared files and the small committed
# corpora in fuzz/corpus/<reader> (.ci/run runs each for 60 s):
#   make fuzz && ./build-fuzz/fuzz/fuzz_c3d ../shared/data/c3d -max_total_time=60
# <reader>_fuzz.cpp is the source of fuzz_<reader>; the two 2D CSV readers share track2d_fuzz.cpp.
set(QUADMOTION_FUZZ_READERS c3d bvh pickle trc marker_csv dlc_csv csv2d markerset_json)
set(fuzz_source_dlc_csv track2d_fuzz.cpp)
set(fuzz_format_dlc_csv kDlc)
set(fuzz_source_csv2d track2d_fuzz.cpp)
set(fuzz_format_csv2d kCsv2d)
set(QUADMOTION_FUZZ_TARGETS)
foreach(reader ${QUADMOTION_FUZZ_READERS})
  if(DEFINED fuzz_source_${reader})
    add_executable(fuzz_${reader} ${fuzz_source_${reader}})
    target_compile_definitions(fuzz_${reader} PRIVATE QUADMOTION_FUZZ_FORMAT=${fuzz_format_${reader}})
  else()
    add_executable(fuzz_${reader} ${reader}_fuzz.cpp)
  endif()
  target_link_libraries(fuzz_${reader} PRIVATE quadmotion::quadmotion)
  target_include_directories(fuzz_${reader} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(fuzz_${reader} PRIVATE ${QUADMOTION_WARNINGS} -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  list(APPEND QUADMOTION_FUZZ_TARGETS fuzz_${reader})
endforeach()

# The JSON API's request parsing (apps/quadmotion/server), seeded with fuzz/serve_corpus.
add_executable(fuzz_serve serve_fuzz.cpp)
target_link_libraries(fuzz_serve PRIVATE quadmotion_server quadmotion::quadmotion)
target_compile_options(fuzz_serve PRIVATE ${QUADMOTION_WARNINGS} -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_serve PRIVATE -fsanitize=fuzzer,address,undefined)
list(APPEND QUADMOTION_FUZZ_TARGETS fuzz_serve)

# `fuzz_all` builds every target; targets.txt lists them for .ci/run (one name a line).
add_custom_target(fuzz_all DEPENDS ${QUADMOTION_FUZZ_TARGETS})
list(JOIN QUADMOTION_FUZZ_TARGETS "\n" QUADMOTION_FUZZ_LINES)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/targets.txt "${QUADMOTION_FUZZ_LINES}\n")
