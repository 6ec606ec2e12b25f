# Small programs, one task each.
add_executable(compare_vhdc compare_vhdc.cpp)
target_link_libraries(compare_vhdc PRIVATE quadmotion::quadmotion)
target_compile_definitions(compare_vhdc PRIVATE QUADMOTION_SHARED_DATA="${QUADMOTION_SHARED_DATA}")
