#include "magmap/navcore/accuracy.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"

namespace magmap {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p % of the data at or below it.
  const double rank = std::ceil(p / 100.0 * v.size());
  const std::size_t i = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(v.size()))) - 1;
  return v[i];
}

double MatlabQuantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  // MATLAB quantile(): the k-th sorted sample (1-based) sits at (k - 0.5) / n;
  // linear between samples, the extremes outside [0.5/n, 1 - 0.5/n].
  const double n = static_cast<double>(v.size());
  const double pos = p / 100.0 * n - 0.5;  // 0-based fractional index
  if (pos <= 0.0) return v.front();
  if (pos >= n - 1.0) return v.back();
  const std::size_t k = static_cast<std::size_t>(std::floor(pos));
  const double f = pos - static_cast<double>(k);
  return v[k] + f * (v[k + 1] - v[k]);
}

namespace {

struct Xy {
  double t, x, y, heading, step_length;
  int floor;
  bool has_floor, checkpoint;
};

std::vector<Xy> ToLocal(const Track& tr, bool use_latlon, const LocalEnu* enu) {
  std::vector<Xy> out;
  out.reserve(tr.points.size());
  for (const auto& p : tr.points) {
    Xy q{p.t_s, 0, 0, p.heading_rad, p.step_length_m, p.floor, p.has_floor, p.checkpoint};
    if (use_latlon) {
      const Eigen::Vector3d e = enu->ToEnu(p.lat_deg, p.lon_deg, 0.0);
      q.x = e.x();
      q.y = e.y();
    } else {
      q.x = p.east_m;
      q.y = p.north_m;
    }
    out.push_back(q);
  }
  return out;
}

// Travelled distance over [t0, t1]: the sum of the step lengths when the
// track is a navigator trajectory (position fixes make its polyline zig-zag,
// which is not distance walked), else the polyline length.
double PathLength(const std::vector<Xy>& v, double t0, double t1) {
  double L = 0;
  if (!v.empty() && std::isfinite(v.front().step_length)) {
    for (const auto& q : v)
      if (q.t > t0 && q.t <= t1 && std::isfinite(q.step_length)) L += q.step_length;
    return L;
  }
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i - 1].t >= t0 && v[i].t <= t1) L += std::hypot(v[i].x - v[i - 1].x, v[i].y - v[i - 1].y);
  return L;
}

}  // namespace

AccuracyReport EvaluateTrack(const Track& estimate, const Track& truth) {
  if (estimate.points.empty() || truth.points.empty())
    throw InputError(truth.path, 0, "", "nothing to compare: a track is empty");
  const bool ll = estimate.points.front().has_latlon && truth.points.front().has_latlon;
  const bool en = estimate.points.front().has_en && truth.points.front().has_en;
  if (!ll && !en)
    throw InputError(truth.path, 0, "",
                     "the estimate and the truth share no coordinates (one has only east/north, "
                     "the other only lat/lon)");
  // Prefer lat/lon: a common frame whatever origins the two used.
  std::unique_ptr<LocalEnu> enu;
  if (ll) enu = std::make_unique<LocalEnu>(truth.points.front().lat_deg, truth.points.front().lon_deg, 0.0);
  const std::vector<Xy> est = ToLocal(estimate, ll, enu.get());
  const std::vector<Xy> tru = ToLocal(truth, ll, enu.get());

  AccuracyReport r;
  std::vector<double> errs, ipin_errs;
  double sum = 0, sum2 = 0, h2 = 0;
  std::size_t j = 0;
  double t_first = NAN, t_last = NAN;
  for (const auto& q : tru) {
    if (q.t < est.front().t || q.t > est.back().t) continue;
    while (j + 1 < est.size() && est[j + 1].t < q.t) ++j;
    const Xy& a = est[j];
    const Xy& b = est[std::min(j + 1, est.size() - 1)];
    const double w = b.t > a.t ? (q.t - a.t) / (b.t - a.t) : 0.0;
    const double x = a.x + w * (b.x - a.x), y = a.y + w * (b.y - a.y);
    const double e = std::hypot(x - q.x, y - q.y);
    errs.push_back(e);
    sum += e;
    sum2 += e * e;
    r.final_m = e;
    if (!std::isfinite(t_first)) t_first = q.t;
    t_last = q.t;
    if (q.checkpoint) {
      r.checkpoint_errors_m.push_back(e);
      // The floor of the latest estimate at or before the checkpoint (the
      // IPIN evaluator's choice), 15 m per floor of difference.
      const Xy& latest = b.t <= q.t + 0.01 ? b : a;
      int floor_diff = 0;
      if (q.has_floor && latest.has_floor) floor_diff = std::abs(latest.floor - q.floor);
      if (floor_diff != 0) ++r.wrong_floors;
      ipin_errs.push_back(e + 15.0 * floor_diff);
    }
    const double h_est = std::isfinite(a.heading) && std::isfinite(b.heading)
                             ? a.heading + w * WrapPi(b.heading - a.heading)
                             : NAN;
    if (std::isfinite(h_est) && std::isfinite(q.heading)) {
      const double dh = RadToDeg(WrapPi(h_est - q.heading));
      h2 += dh * dh;
      ++r.heading_n;
    }
  }
  if (errs.empty())
    throw InputError(truth.path, 0, "t_s", "the estimate and the truth do not overlap in time");
  r.n = static_cast<int>(errs.size());
  r.mean_m = sum / r.n;
  r.rms_m = std::sqrt(sum2 / r.n);
  r.p50_m = Percentile(errs, 50);
  r.p75_m = Percentile(errs, 75);
  r.p95_m = Percentile(errs, 95);
  r.max_m = *std::max_element(errs.begin(), errs.end());
  r.checkpoints = static_cast<int>(r.checkpoint_errors_m.size());
  if (r.checkpoints > 0) {
    double s = 0;
    for (double e : r.checkpoint_errors_m) s += e;
    r.checkpoint_mean_m = s / r.checkpoints;
    r.checkpoint_p75_m = Percentile(r.checkpoint_errors_m, 75);
    r.checkpoint_max_m = *std::max_element(r.checkpoint_errors_m.begin(), r.checkpoint_errors_m.end());
    r.ipin_score_m = MatlabQuantile(ipin_errs, 75);
  }
  r.truth_distance_m = PathLength(tru, t_first, t_last);
  r.estimate_distance_m = PathLength(est, t_first, t_last);
  if (r.truth_distance_m > 0) {
    r.distance_error_pct = 100.0 * (r.estimate_distance_m - r.truth_distance_m) / r.truth_distance_m;
    r.final_error_pct_of_distance = 100.0 * r.final_m / r.truth_distance_m;
    r.mean_error_pct_of_distance = 100.0 * r.mean_m / r.truth_distance_m;
  }
  if (r.heading_n > 0) r.heading_rms_deg = std::sqrt(h2 / r.heading_n);
  return r;
}

}  // namespace magmap
