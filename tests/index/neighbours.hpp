// Shared by the index tests: kNN answers compared bit for bit (rows and distances, in order).
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "quadmotion/index.hpp"

namespace quadmotion::index::test {

inline void expect_same(const std::vector<Neighbour>& got, const std::vector<Neighbour>& want,
                        const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].row, want[i].row) << what << " rank " << i;
    ASSERT_EQ(got[i].distance, want[i].distance) << what << " rank " << i;
  }
}

}  // namespace quadmotion::index::test
