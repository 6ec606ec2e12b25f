# The evaluation layer (include/quadmotion/eval/): the experiments of the paper and their
# figures, over the algorithm modules. Only this layer and the CLI use report.
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/retrieval.cpp)
