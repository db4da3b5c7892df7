#include "toolpose/machine/rate.hpp"

#include <gtest/gtest.h>

namespace toolpose::machine {
namespace {

TEST(Rate, ZeroOrAFiniteNumberInRange) {
  for (const char* good : {"0", "0.0", "0.001", "1", "50", "1e6", "1000000"}) {
    EXPECT_TRUE(parse_rate(good).has_value()) << good;
  }
  EXPECT_EQ(*parse_rate("2.5"), 2.5);
  for (const char* bad : {"", " 1", "1 ", "inf", "-inf", "nan", "1e300", "1e-9", "1e-11", "0.0009",
                          "1000000.5", "-1", "-0.5", "5x", "0x10"}) {
    EXPECT_FALSE(parse_rate(bad).has_value()) << bad;
  }
  EXPECT_TRUE(valid_rate(0));
  EXPECT_FALSE(valid_rate(1e-4));
  EXPECT_EQ(rate_error("max_rate_hz", "1e-11", "every pose"),
            "max_rate_hz: '1e-11' is not a rate: give 0 (every pose) or a number from 0.001 to "
            "1000000");
}

}  // namespace
}  // namespace toolpose::machine
