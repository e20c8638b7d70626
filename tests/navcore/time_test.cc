// Dates and decimal years as the WMM software defines them.
#include "magmap/navcore/time.h"

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

TEST(TimeTest, DecimalYearFollowsTheWmmConvention) {
  EXPECT_DOUBLE_EQ(DecimalYear({2025, 1, 1}), 2025.0);
  EXPECT_NEAR(DecimalYear({2025, 7, 2}), 2025.0 + 182.0 / 365.0, 1e-12);
  EXPECT_NEAR(DecimalYear({2028, 12, 31}), 2028.0 + 365.0 / 366.0, 1e-12);
}

TEST(TimeTest, ParsesAndRejectsIsoDates) {
  const CivilDate d = ParseIsoDate("2026-02-28");
  EXPECT_EQ(d.year, 2026);
  EXPECT_EQ(d.month, 2);
  EXPECT_EQ(d.day, 28);
  EXPECT_EQ(FormatIsoDate(d), "2026-02-28");
  EXPECT_THROW(ParseIsoDate("2026-02-29"), InputError);
  EXPECT_NO_THROW(ParseIsoDate("2028-02-29"));
  EXPECT_THROW(ParseIsoDate("2026-13-01"), InputError);
  EXPECT_THROW(ParseIsoDate("26-01-01"), InputError);
  EXPECT_THROW(ParseIsoDate("2026-01-01x"), InputError);
  EXPECT_THROW(ParseIsoDate(""), InputError);
}

TEST(TimeTest, CivilDaysRoundTrip) {
  EXPECT_EQ(DaysFromCivil({1970, 1, 1}), 0);
  EXPECT_EQ(DaysFromCivil({2000, 3, 1}), 11017);
  for (long z = -1000; z < 40000; z += 37) {
    const CivilDate c = CivilFromDays(z);
    EXPECT_EQ(DaysFromCivil(c), z);
  }
  // 2023-06-14T08:00:00Z, the IPIN 2023 logs' day.
  EXPECT_NEAR(DecimalYearFromUnix(1686729600.0), 2023.0 + (164.0 + 8.0 / 24.0) / 365.0, 1e-9);
}

TEST(FramesTest, WrapsAngles) {
  EXPECT_NEAR(WrapPi(3.0 * kPi / 2.0), -kPi / 2.0, 1e-12);
  EXPECT_NEAR(WrapPi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapPi(kPi), kPi, 1e-12);
  EXPECT_NEAR(Wrap2Pi(-0.5), 2.0 * kPi - 0.5, 1e-12);
  EXPECT_NEAR(AzimuthOf(1.0, 0.0), kPi / 2.0, 1e-12);  // east is 90 degrees
  EXPECT_NEAR(AzimuthOf(0.0, -1.0), kPi, 1e-12);
}

}  // namespace
}  // namespace magmap
