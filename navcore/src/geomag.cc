#include "magmap/navcore/geomag.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84F = 1.0 / 298.257223563;
constexpr double kGeomagRefRadius_m = 6371200.0;  // WMM report, Eq. 4
constexpr double kValidityYears = 5.0;

inline int Index(int n, int m) { return n * (n + 1) / 2 + m; }

// Parses a number; throws InputError naming the place when it is not one.
double ParseNumber(const std::string& token, const std::string& path, std::size_t line,
                   const char* field) {
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size() || !std::isfinite(v))
    throw InputError(path, line, field, "expected a number, got '" + token + "'");
  return v;
}

// "MM/DD/YYYY" -> decimal year; NaN when the text is not such a date.
double ParseReleaseDate(const std::string& text) {
  int m = 0, d = 0, y = 0;
  if (std::sscanf(text.c_str(), "%d/%d/%d", &m, &d, &y) != 3) return NAN;
  if (m < 1 || m > 12 || d < 1 || d > 31 || y < 1900) return NAN;
  return DecimalYear(CivilDate{y, m, d});
}

}  // namespace

GeomagneticModel GeomagneticModel::LoadCof(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw RuntimeError("cannot open geomagnetic model file '" + path + "'");
  GeomagneticModel model;
  model.path_ = path;
  std::string text;
  std::size_t line_no = 0;
  bool have_header = false;
  while (std::getline(in, text)) {
    ++line_no;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream ls(text);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    if (!have_header) {
      if (tok.size() < 2)
        throw InputError(path, line_no, "header", "expected 'EPOCH NAME [RELEASE-DATE]'");
      model.epoch_ = ParseNumber(tok[0], path, line_no, "epoch");
      model.name_ = tok[1];
      const double release = tok.size() >= 3 ? ParseReleaseDate(tok[2]) : NAN;
      model.valid_from_ = std::isfinite(release) ? release : model.epoch_;
      model.valid_until_ = model.valid_from_ + kValidityYears;
      have_header = true;
      continue;
    }
    // End marker: a line of 9s (not a degree-9 coefficient line).
    if (tok.size() == 1 && tok[0].size() >= 8 && tok[0].find_first_not_of('9') == std::string::npos)
      break;
    if (tok.size() != 6)
      throw InputError(path, line_no, "coefficients",
                       "expected 6 values 'n m g h gdot hdot', got " +
                           std::to_string(tok.size()));
    const double nd = ParseNumber(tok[0], path, line_no, "n");
    const double md = ParseNumber(tok[1], path, line_no, "m");
    const int n = static_cast<int>(nd), m = static_cast<int>(md);
    if (nd != n || md != m || n < 1 || n > 720 || m < 0 || m > n)
      throw InputError(path, line_no, "n/m",
                       "degree and order must be integers with 1 <= n, 0 <= m <= n");
    if (n > model.max_degree_) {
      model.max_degree_ = n;
      const std::size_t size = static_cast<std::size_t>(Index(n, n) + 1);
      model.g_.resize(size, 0.0);
      model.h_.resize(size, 0.0);
      model.gdot_.resize(size, 0.0);
      model.hdot_.resize(size, 0.0);
    }
    const int k = Index(n, m);
    model.g_[k] = ParseNumber(tok[2], path, line_no, "g");
    model.h_[k] = ParseNumber(tok[3], path, line_no, "h");
    model.gdot_[k] = ParseNumber(tok[4], path, line_no, "gdot");
    model.hdot_[k] = ParseNumber(tok[5], path, line_no, "hdot");
  }
  if (!have_header) throw InputError(path, line_no, "header", "empty geomagnetic model file");
  if (model.max_degree_ == 0)
    throw InputError(path, line_no, "coefficients", "no coefficients in the file");
  return model;
}

GeomagneticModel GeomagneticModel::LoadDefault() {
  return LoadCof(FindDataFile("models/WMM2025.COF"));
}

std::string GeomagneticModel::ValidityWarning(double decimal_year) const {
  if (IsValidAt(decimal_year)) return {};
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "warning: date %.3f is outside the validity of %s (%.3f to %.3f); "
                "the field is extrapolated and may be wrong",
                decimal_year, name_.c_str(), valid_from_, valid_until_);
  return buf;
}

GeomagElements GeomagneticModel::Evaluate(double lat_deg, double lon_deg, double height_m,
                                          double decimal_year) const {
  lat_deg = std::max(-90.0, std::min(90.0, lat_deg));
  const double lat = DegToRad(lat_deg);
  const double lon = DegToRad(lon_deg);

  // Geodetic -> geocentric spherical (WMM report Eqs. 7-8).
  const double e2 = kWgs84F * (2.0 - kWgs84F);
  const double sin_lat = std::sin(lat), cos_lat = std::cos(lat);
  const double rc = kWgs84A_m / std::sqrt(1.0 - e2 * sin_lat * sin_lat);
  const double p = (rc + height_m) * cos_lat;
  const double z = (rc * (1.0 - e2) + height_m) * sin_lat;
  const double r = std::hypot(p, z);
  const double lat_c = std::asin(z / r);  // geocentric latitude phi'
  const double t = std::sin(lat_c);
  const double u = std::cos(lat_c);

  const int N = max_degree_;
  const std::size_t size = static_cast<std::size_t>(Index(N, N) + 1);
  // Q[n,m] = P_n^m / u^m and dQ/dt, by the Schmidt recursions
  //   Q_m^m = sqrt((2m-1)/(2m)) Q_{m-1}^{m-1}  (Q_1^1 = Q_0^0 = 1),
  //   Q_n^m = [(2n-1) t Q_{n-1}^m - sqrt((n-1)^2 - m^2) Q_{n-2}^m] / sqrt(n^2 - m^2).
  std::vector<double> Q(size, 0.0), dQ(size, 0.0);
  Q[0] = 1.0;
  for (int m = 0; m <= N; ++m) {
    if (m >= 1) {
      const double f = m == 1 ? 1.0 : std::sqrt((2.0 * m - 1.0) / (2.0 * m));
      Q[Index(m, m)] = f * Q[Index(m - 1, m - 1)];
      dQ[Index(m, m)] = 0.0;
    }
    for (int n = m + 1; n <= N; ++n) {
      const double k1 = 2.0 * n - 1.0;
      const double k2 = n - 1 >= m ? std::sqrt(static_cast<double>((n - 1) * (n - 1) - m * m)) : 0.0;
      const double den = std::sqrt(static_cast<double>(n * n - m * m));
      const double q1 = Q[Index(n - 1, m)], dq1 = dQ[Index(n - 1, m)];
      const double q2 = n - 2 >= m ? Q[Index(n - 2, m)] : 0.0;
      const double dq2 = n - 2 >= m ? dQ[Index(n - 2, m)] : 0.0;
      Q[Index(n, m)] = (k1 * t * q1 - k2 * q2) / den;
      dQ[Index(n, m)] = (k1 * (q1 + t * dq1) - k2 * dq2) / den;
    }
  }

  const double dt_years = decimal_year - epoch_;
  double Xp = 0.0, Yp = 0.0, Zp = 0.0;  // geocentric north, east, down (nT)
  const double ratio = kGeomagRefRadius_m / r;
  double ratio_pow = ratio * ratio;  // (a/r)^(n+2) for n = 0
  for (int n = 1; n <= N; ++n) {
    ratio_pow *= ratio;
    double u_pow_m1 = 1.0;  // u^(m-1) for m >= 1
    for (int m = 0; m <= n; ++m) {
      const int k = Index(n, m);
      const double g = g_[k] + dt_years * gdot_[k];
      const double h = h_[k] + dt_years * hdot_[k];
      const double cm = std::cos(m * lon), sm = std::sin(m * lon);
      const double a_term = g * cm + h * sm;
      double P, dP_dphi, mP_over_u;
      if (m == 0) {
        P = Q[k];
        dP_dphi = u * dQ[k];
        mP_over_u = 0.0;
      } else {
        // P = u^m Q;  dP/dphi' = u^(m-1) (u^2 dQ/dt - m t Q);  m P/u = m u^(m-1) Q.
        P = u_pow_m1 * u * Q[k];
        dP_dphi = u_pow_m1 * (u * u * dQ[k] - m * t * Q[k]);
        mP_over_u = m * u_pow_m1 * Q[k];
        u_pow_m1 *= u;
      }
      // WMM report Eqs. 10-12.
      Xp += -ratio_pow * a_term * dP_dphi;
      Yp += ratio_pow * (g * sm - h * cm) * mP_over_u;
      Zp += -(n + 1) * ratio_pow * a_term * P;
    }
  }

  // Rotate into the geodetic frame (WMM report Eq. 17).
  const double psi = lat_c - lat;
  GeomagElements e;
  e.north_nT = Xp * std::cos(psi) - Zp * std::sin(psi);
  e.east_nT = Yp;
  e.down_nT = Xp * std::sin(psi) + Zp * std::cos(psi);
  e.horizontal_nT = std::hypot(e.north_nT, e.east_nT);
  e.total_nT = std::hypot(e.horizontal_nT, e.down_nT);
  e.inclination_deg = RadToDeg(std::atan2(e.down_nT, e.horizontal_nT));
  e.declination_deg = RadToDeg(std::atan2(e.east_nT, e.north_nT));
  return e;
}

double GeomagneticModel::DeclinationRad(double lat_deg, double lon_deg, double height_m,
                                        double decimal_year) const {
  return DegToRad(Evaluate(lat_deg, lon_deg, height_m, decimal_year).declination_deg);
}

}  // namespace magmap
