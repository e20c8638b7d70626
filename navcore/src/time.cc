#include "magmap/navcore/time.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "magmap/navcore/errors.h"

namespace magmap {

bool IsLeapYear(int year) { return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0; }
int DaysInYear(int year) { return IsLeapYear(year) ? 366 : 365; }

namespace {
int DaysInMonth(int year, int month) {
  static const int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return month == 2 && IsLeapYear(year) ? 29 : kDays[month - 1];
}
}  // namespace

CivilDate ParseIsoDate(const std::string& text, const std::string& field) {
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (text.size() != 10 || std::sscanf(text.c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) != 3 ||
      text[4] != '-' || text[7] != '-')
    throw InputError("", 0, field, "expected a date as YYYY-MM-DD, got '" + text + "'");
  if (y < 1900 || y > 2200 || m < 1 || m > 12 || d < 1 || d > DaysInMonth(y, m))
    throw InputError("", 0, field, "no such date '" + text + "'");
  return CivilDate{y, m, d};
}

std::string FormatIsoDate(const CivilDate& d) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", d.year, d.month, d.day);
  return buf;
}

int DayOfYear(const CivilDate& d) {
  int doy = d.day;
  for (int m = 1; m < d.month; ++m) doy += DaysInMonth(d.year, m);
  return doy;
}

double DecimalYear(const CivilDate& d) {
  return d.year + (DayOfYear(d) - 1) / static_cast<double>(DaysInYear(d.year));
}

// Howard Hinnant's days_from_civil / civil_from_days (public domain).
long DaysFromCivil(const CivilDate& c) {
  const long y = c.year - (c.month <= 2 ? 1 : 0);
  const long era = (y >= 0 ? y : y - 399) / 400;
  const long yoe = y - era * 400;
  const long mp = (c.month + 9) % 12;
  const long doy = (153 * mp + 2) / 5 + c.day - 1;
  const long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

CivilDate CivilFromDays(long z) {
  z += 719468;
  const long era = (z >= 0 ? z : z - 146096) / 146097;
  const long doe = z - era * 146097;
  const long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long y = yoe + era * 400;
  const long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long mp = (5 * doy + 2) / 153;
  const int d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  const int m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  return CivilDate{static_cast<int>(y + (m <= 2 ? 1 : 0)), m, d};
}

double DecimalYearFromUnix(double unix_s) {
  const double days = std::floor(unix_s / 86400.0);
  const CivilDate d = CivilFromDays(static_cast<long>(days));
  const double day_fraction = (unix_s - days * 86400.0) / 86400.0;
  return d.year + (DayOfYear(d) - 1 + day_fraction) / static_cast<double>(DaysInYear(d.year));
}

CivilDate TodayUtc() {
  using namespace std::chrono;
  const auto secs = duration_cast<seconds>(system_clock::now().time_since_epoch()).count();
  return CivilFromDays(static_cast<long>(secs / 86400));
}

}  // namespace magmap
