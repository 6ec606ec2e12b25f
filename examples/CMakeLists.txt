# Small programs, one task each. 01-05 are a ladder from reading a file to reconstructing 3D
# from 2D (README "Examples"); each runs as a CTest test (example.<name>) on ../shared/data
# when present, else on the synthetic generator. They use the algorithm API only.
set(QUADMOTION_EXAMPLES 01_read_file 02_pose_search 03_motion_search 04_stream_recognition 05_reconstruct_2d)
foreach(name ${QUADMOTION_EXAMPLES} compare_vhdc)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE quadmotion::quadmotion)
  target_compile_options(${name} PRIVATE ${QUADMOTION_WARNINGS})
  target_compile_definitions(${name} PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}")
endforeach()

if(QUADMOTION_BUILD_TESTS)
  foreach(name ${QUADMOTION_EXAMPLES})
    add_test(NAME example.${name} COMMAND ${name})
    set_tests_properties(example.${name} PROPERTIES TIMEOUT 600)
  endforeach()
endif()
