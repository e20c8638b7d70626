// Civil dates and the time scales magmap uses.
//
// Log samples carry seconds from the log's start (t_s); the absolute UTC
// epoch of t_s = 0 is kept beside them as Unix seconds (start_unix_s). The
// geomagnetic model wants a decimal year.
#pragma once

#include <string>

namespace magmap {

struct CivilDate {
  int year = 2025;
  int month = 1;  // 1..12
  int day = 1;    // 1..31
};

// Parses "YYYY-MM-DD" (the ISO calendar date). Throws InputError naming
// `field` when the text is not a valid date.
CivilDate ParseIsoDate(const std::string& text, const std::string& field = "date");
std::string FormatIsoDate(const CivilDate& d);

bool IsLeapYear(int year);
int DaysInYear(int year);
// Day of the year, 1 for January 1st. Precondition: a valid date.
int DayOfYear(const CivilDate& d);

// Decimal year as the WMM software defines it: year + (day_of_year - 1) /
// days_in_year (so 2025-01-01 is 2025.0, 2025-07-02 is 2025.4986).
double DecimalYear(const CivilDate& d);
// Decimal year of a Unix time (seconds since 1970-01-01T00:00:00Z), with
// the fraction of the day included.
double DecimalYearFromUnix(double unix_s);

// Days since 1970-01-01 of a civil date (proleptic Gregorian) and back.
long DaysFromCivil(const CivilDate& d);
CivilDate CivilFromDays(long days);

// Today's date in UTC from the system clock.
CivilDate TodayUtc();

}  // namespace magmap
