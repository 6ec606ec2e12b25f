quadmotion_test(report)
