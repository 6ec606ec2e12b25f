quadmotion_test(knn_index)
