# CLI tests run the real binary through run_cli (tests/test_support.hpp).
quadmotion_test(convert)
quadmotion_test(data)
quadmotion_test(rates)
