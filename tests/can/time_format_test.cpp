#include "toolpose/can/time_format.hpp"

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

TEST(TimeFormat, ContractExample) {
  EXPECT_EQ(iso_time(1765000000000125000), "2025-12-06T05:46:40.000125Z");
}

TEST(TimeFormat, EpochLeapDayAndTruncation) {
  EXPECT_EQ(iso_time(0), "1970-01-01T00:00:00.000000Z");
  EXPECT_EQ(iso_time(951782400'000000999), "2000-02-29T00:00:00.000000Z");  // ns truncated
  EXPECT_EQ(iso_time(1436516252249713000), "2015-07-10T08:17:32.249713Z");
  EXPECT_EQ(iso_time(4102444799'999999000), "2099-12-31T23:59:59.999999Z");
}

}  // namespace
}  // namespace toolpose::can
