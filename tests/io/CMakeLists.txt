# Reader/writer tests; each entry is added once its source exists.
foreach(t c3d_test c3d_mutation_test bvh_test bvh_mutation_test text_test keypoints2d_test io_test)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
    quadmotion_test(test_io_${t} ${t}.cpp)
  endif()
endforeach()
