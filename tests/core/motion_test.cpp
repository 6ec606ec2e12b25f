#include "quadmotion/motion.hpp"

#include <gtest/gtest.h>

#include "quadmotion/error.hpp"

using namespace quadmotion;

TEST(Motion, AllocatesNaNAndIndexes) {
  Motion m(4, {"A", "B"}, 120.0);
  EXPECT_EQ(m.xyz.size(), 4u * 2 * 3);
  EXPECT_DOUBLE_EQ(m.missing_fraction(), 1.0);
  m.at(2, 1)[0] = 1.f;
  m.at(2, 1)[1] = 2.f;
  m.at(2, 1)[2] = 3.f;
  EXPECT_TRUE(m.present(2, 1));
  EXPECT_FALSE(m.present(2, 0));
  EXPECT_FLOAT_EQ(m.xyz[(2 * 2 + 1) * 3 + 2], 3.f);
  EXPECT_DOUBLE_EQ(m.missing_fraction(), 7.0 / 8.0);
  EXPECT_EQ(m.marker_index("B"), 1);
  EXPECT_EQ(m.marker_index("C"), -1);
  EXPECT_NEAR(m.duration(), 4.0 / 120.0, 1e-12);
  EXPECT_NO_THROW(m.validate());
}

TEST(Motion, ValidateRejectsInconsistentData) {
  Motion m(2, {"A", "A"}, 60.0);
  EXPECT_THROW(m.validate(), InvalidArgument);
  Motion z(2, {"A"}, 0.0);
  EXPECT_THROW(z.validate(), InvalidArgument);
  Motion b(2, {"A"}, 60.0);
  b.xyz.pop_back();
  try {
    b.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("quadmotion: "), std::string::npos);
  }
}

TEST(Track2D, Basics) {
  Track2D t(3, {"nose", "withers"}, 30.0);
  EXPECT_EQ(t.xy.size(), 12u);
  t.at(1, 1)[0] = 5;
  t.at(1, 1)[1] = 6;
  EXPECT_TRUE(t.present(1, 1));
  EXPECT_NEAR(t.missing_fraction(), 5.0 / 6.0, 1e-12);
  EXPECT_EQ(t.point_index("withers"), 1);
}
