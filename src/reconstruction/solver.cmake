# The reconstructor, its results and its evaluation (owner: recon-solver).
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/reconstructor.cpp
  ${CMAKE_CURRENT_LIST_DIR}/result.cpp
  ${CMAKE_CURRENT_LIST_DIR}/evaluation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/figures.cpp)
