include(${CMAKE_CURRENT_LIST_DIR}/index.cmake OPTIONAL)
include(${CMAKE_CURRENT_LIST_DIR}/solver.cmake OPTIONAL)
