# The evaluation layer (include/quadmotion/eval/): the experiments of the paper and their
# figures, over the algorithm modules. Only this layer and the CLI use report.
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/retrieval.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognition.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognition_figures.cpp)
# Reconstruction from 2D (the paper's figure 6) and recognition from 2D.
target_sources(quadmotion PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/reconstruction.cpp
  ${CMAKE_CURRENT_LIST_DIR}/reconstruction_figures.cpp
  ${CMAKE_CURRENT_LIST_DIR}/recognition2d.cpp)
