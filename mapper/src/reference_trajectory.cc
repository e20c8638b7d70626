// Reference positions of a survey track (see reference_trajectory.h).
#include "magmap/mapper/reference_trajectory.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/step_length.h"

namespace magmap {
namespace {

constexpr int kNoFloor = std::numeric_limits<int>::min();

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// A reference point's east/north in the site frame, or false when it has
// neither local coordinates nor (with a frame) lat/lon.
bool LocalPosition(const ReferencePoint& r, const LocalEnu* enu, Eigen::Vector2d* p) {
  if (r.has_local && std::isfinite(r.east_m) && std::isfinite(r.north_m)) {
    *p = {r.east_m, r.north_m};
    return true;
  }
  if (r.has_latlon && enu != nullptr && std::isfinite(r.lat_deg) && std::isfinite(r.lon_deg)) {
    const Eigen::Vector3d e = enu->ToEnu(r.lat_deg, r.lon_deg, 0.0);
    *p = e.head<2>();
    return true;
  }
  return false;
}

// The dead-reckoned shape of the walk in the gyro-yaw level frame: one
// point per detected step, E += L sin(psi), N += L cos(psi), psi the level
// azimuth of the forward axis at the step (its yaw is the gyro's: the
// shape is right up to a rotation, which the checkpoints fix).
struct DrShape {
  std::vector<double> t_s;
  std::vector<Eigen::Vector2d> p;
  bool ok() const { return t_s.size() >= 2; }
  Eigen::Vector2d At(double t) const {
    if (t <= t_s.front()) return p.front();
    if (t >= t_s.back()) return p.back();
    const auto it = std::upper_bound(t_s.begin(), t_s.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - t_s.begin());
    const double u = (t - t_s[k - 1]) / (t_s[k] - t_s[k - 1]);
    return (1.0 - u) * p[k - 1] + u * p[k];
  }
};

DrShape DeadReckonShape(const SensorLog& log, const ReferenceOptions& options) {
  DrShape shape;
  if (log.acc_mps2.size() < 10 || log.gyro_radps.size() < 10) return shape;
  Eigen::Vector3d fwd = options.forward_axis_body, fb = options.fallback_axis_body;
  if (!fwd.allFinite() || !fb.allFinite()) DefaultForwardAxes(log.axes, &fwd, &fb);

  std::vector<double> acc_t, acc_norm;
  acc_t.reserve(log.acc_mps2.size());
  acc_norm.reserve(log.acc_mps2.size());
  for (const Vec3Sample& a : log.acc_mps2) {
    acc_t.push_back(a.t_s);
    acc_norm.push_back(a.v.norm());
  }
  const std::vector<StepEvent> steps = StepDetector::DetectAll(acc_t, acc_norm, options.steps);
  if (steps.size() < 2) return shape;

  // Level azimuth of the forward axis at each step: run the attitude filter
  // over the gyro with the latest accelerometer sample.
  LogAttitudeReplay att(log.acc_mps2, options.attitude);
  std::size_t is = 1;
  const StepLengthModel length_model;
  Eigen::Vector2d pos = Eigen::Vector2d::Zero();
  shape.t_s.push_back(steps.front().t_s);
  shape.p.push_back(pos);
  for (const Vec3Sample& g : log.gyro_radps) {
    att.Advance(g);
    while (is < steps.size() && steps[is].t_s <= g.t_s) {
      const double psi = AxisAzimuth(att.estimator().R_lvl_body(), fwd, fb);
      const double len = length_model.Length(steps[is]);
      pos += len * Eigen::Vector2d(std::sin(psi), std::cos(psi));
      shape.t_s.push_back(steps[is].t_s);
      shape.p.push_back(pos);
      ++is;
    }
  }
  return shape;
}

struct Checkpoint {
  double t_s;
  Eigen::Vector2d p;
  int floor;
};

}  // namespace

const char* ReferenceKindName(ReferenceKind k) {
  switch (k) {
    case ReferenceKind::kAuto: return "auto";
    case ReferenceKind::kTrajectory: return "trajectory";
    case ReferenceKind::kCheckpoints: return "checkpoints";
    case ReferenceKind::kGnss: return "gnss";
  }
  return "auto";
}

ReferenceKind ParseReferenceKind(const std::string& text, const std::string& field) {
  for (ReferenceKind k : {ReferenceKind::kAuto, ReferenceKind::kTrajectory,
                          ReferenceKind::kCheckpoints, ReferenceKind::kGnss})
    if (text == ReferenceKindName(k)) return k;
  throw InputError("", 0, field,
                   "unknown reference kind '" + text +
                       "' (expected auto, trajectory, checkpoints or gnss)");
}

void DefaultForwardAxes(AxisConvention axes, Eigen::Vector3d* forward_body,
                        Eigen::Vector3d* fallback_body) {
  switch (axes) {
    case AxisConvention::kFlu:
      *forward_body = Eigen::Vector3d::UnitX();
      *fallback_body = Eigen::Vector3d::UnitZ();
      break;
    case AxisConvention::kFrd:
      *forward_body = Eigen::Vector3d::UnitX();
      *fallback_body = -Eigen::Vector3d::UnitZ();
      break;
    default:
      *forward_body = Eigen::Vector3d::UnitY();
      *fallback_body = -Eigen::Vector3d::UnitZ();
      break;
  }
}

ReferenceKind DetectReferenceKind(const SensorLog& log) {
  if (log.reference.size() >= 2) {
    std::vector<double> dt;
    dt.reserve(log.reference.size());
    for (std::size_t k = 1; k < log.reference.size(); ++k)
      dt.push_back(log.reference[k].t_s - log.reference[k - 1].t_s);
    return Median(dt) <= kTrajectoryMaxInterval_s ? ReferenceKind::kTrajectory
                                                  : ReferenceKind::kCheckpoints;
  }
  if (log.gnss.size() >= 2) return ReferenceKind::kGnss;
  return ReferenceKind::kAuto;
}

void ReferenceTrajectory::Reserve(std::size_t n) {
  t_s_.reserve(n);
  p_en_m_.reserve(n);
  sigma_m_.reserve(n);
  floor_.reserve(n);
}

void ReferenceTrajectory::Add(double t_s, const Eigen::Vector2d& p_en_m, double sigma_m,
                              bool has_floor, int floor) {
  t_s_.push_back(t_s);
  p_en_m_.push_back(p_en_m);
  sigma_m_.push_back(sigma_m);
  floor_.push_back(has_floor ? floor : kNoFloor);
}

PositionEstimate ReferenceTrajectory::At(double t_s) const {
  PositionEstimate out;
  if (t_s_.empty() || !(t_s >= t_s_.front()) || !(t_s <= t_s_.back())) return out;
  auto it = std::upper_bound(t_s_.begin(), t_s_.end(), t_s);
  std::size_t k = static_cast<std::size_t>(it - t_s_.begin());
  if (k == t_s_.size()) k = t_s_.size() - 1;  // t == t_end
  if (k == 0) k = 1;
  const double t0 = t_s_[k - 1], t1 = t_s_[k];
  if (t1 - t0 > max_gap_s_) return out;
  const double u = t1 > t0 ? (t_s - t0) / (t1 - t0) : 0.0;
  out.valid = true;
  out.p_en_m = (1.0 - u) * p_en_m_[k - 1] + u * p_en_m_[k];
  out.sigma_m = (1.0 - u) * sigma_m_[k - 1] + u * sigma_m_[k];
  const int f = u < 0.5 ? floor_[k - 1] : floor_[k];
  out.has_floor = f != kNoFloor;
  out.floor = out.has_floor ? f : 0;
  return out;
}

ReferenceTrajectory BuildReferenceTrajectory(const SensorLog& log, ReferenceKind kind,
                                             const LocalEnu* enu,
                                             const ReferenceOptions& options) {
  if (kind == ReferenceKind::kAuto) kind = DetectReferenceKind(log);
  ReferenceTrajectory ref;
  const std::string& src = log.source_path;

  if (kind == ReferenceKind::kTrajectory) {
    ref.SetKind(kind, options.trajectory_max_gap_s);
    ref.Reserve(log.reference.size());
    for (const ReferencePoint& r : log.reference) {
      Eigen::Vector2d p;
      if (!LocalPosition(r, enu, &p)) continue;
      ref.Add(r.t_s, p, options.trajectory_sigma_m, r.has_floor, r.floor);
    }
    if (ref.empty())
      throw InputError(src, 0, "reference",
                       "the log has no reference trajectory with positions (give --reference)");
    return ref;
  }

  if (kind == ReferenceKind::kCheckpoints) {
    std::vector<Checkpoint> cps;
    for (const ReferencePoint& r : log.reference) {
      Eigen::Vector2d p;
      if (!LocalPosition(r, enu, &p)) continue;
      if (!cps.empty() && r.t_s <= cps.back().t_s) continue;  // time order (validated log)
      cps.push_back({r.t_s, p, r.has_floor ? r.floor : kNoFloor});
    }
    if (cps.size() < 2)
      throw InputError(src, 0, "reference",
                       "fewer than two checkpoints with positions: no reference positions");
    const DrShape shape = DeadReckonShape(log, options);
    ref.SetKind(kind, options.checkpoint_max_gap_s);
    const double s0 = options.checkpoint_sigma_m;
    for (std::size_t k = 0; k + 1 < cps.size(); ++k) {
      const Checkpoint& a = cps[k];
      const Checkpoint& b = cps[k + 1];
      const bool has_floor = a.floor != kNoFloor;
      const Eigen::Vector2d chord = b.p - a.p;
      // The DR points strictly inside the segment, mapped by the similarity
      // z -> a + q (z - d_a), q = (b - a) / (d_b - d_a) as complex numbers.
      std::vector<double> ts;
      std::vector<Eigen::Vector2d> ps;
      if (shape.ok() && chord.norm() > 0.5) {
        const Eigen::Vector2d da = shape.At(a.t_s), db = shape.At(b.t_s);
        const std::complex<double> dd(db.x() - da.x(), db.y() - da.y());
        const std::complex<double> cc(chord.x(), chord.y());
        if (std::abs(dd) > 0.5) {
          const std::complex<double> q = cc / dd;
          // A DR segment more than twice too long or short is not a shape
          // worth trusting (a missed stop, a misdetected walk): straight line.
          if (std::abs(q) > 0.5 && std::abs(q) < 2.0) {
            for (std::size_t i = 0; i < shape.t_s.size(); ++i) {
              if (shape.t_s[i] <= a.t_s || shape.t_s[i] >= b.t_s) continue;
              const Eigen::Vector2d z = shape.p[i] - da;
              const std::complex<double> w = q * std::complex<double>(z.x(), z.y());
              ts.push_back(shape.t_s[i]);
              ps.push_back(a.p + Eigen::Vector2d(w.real(), w.imag()));
            }
          }
        }
      }
      double drift_frac = options.checkpoint_drift_frac;
      if (ts.empty()) {
        // No DR shape: a straight line in time, less certain (the walker
        // may not have walked straight).
        ts.push_back(0.5 * (a.t_s + b.t_s));
        ps.push_back(0.5 * (a.p + b.p));
        drift_frac = std::max(drift_frac, 0.1);
      }
      // Path distances from a (cumulative) to weigh the sigma.
      std::vector<double> dist(ts.size() + 2, 0.0);
      Eigen::Vector2d prev = a.p;
      for (std::size_t i = 0; i < ts.size(); ++i) {
        dist[i + 1] = dist[i] + (ps[i] - prev).norm();
        prev = ps[i];
      }
      dist[ts.size() + 1] = dist[ts.size()] + (b.p - prev).norm();
      const double total = dist.back();
      if (k == 0) ref.Add(a.t_s, a.p, s0, has_floor, a.floor);
      for (std::size_t i = 0; i < ts.size(); ++i) {
        const double d = std::min(dist[i + 1], total - dist[i + 1]);
        ref.Add(ts[i], ps[i], s0 + drift_frac * d, has_floor, a.floor);
      }
      ref.Add(b.t_s, b.p, s0, b.floor != kNoFloor, b.floor);
    }
    return ref;
  }

  if (kind == ReferenceKind::kGnss) {
    if (enu == nullptr)
      throw InputError(src, 0, "gnss", "GNSS references need the site origin");
    ref.SetKind(kind, options.gnss_max_gap_s);
    for (const GnssFix& g : log.gnss) {
      if (!std::isfinite(g.lat_deg) || !std::isfinite(g.lon_deg)) continue;
      const double acc = std::isfinite(g.h_accuracy_m) ? g.h_accuracy_m : 10.0;
      if (acc > options.gnss_max_accuracy_m) continue;
      const Eigen::Vector3d e = enu->ToEnu(g.lat_deg, g.lon_deg, 0.0);
      ref.Add(g.t_s, e.head<2>(), std::max(acc, options.gnss_min_sigma_m), false, 0);
    }
    if (ref.empty())
      throw InputError(src, 0, "gnss", "fewer than two usable GNSS fixes: no reference positions");
    return ref;
  }
  throw InputError(src, 0, "reference",
                   "the log has no reference positions (no reference points, no GNSS); "
                   "give a ground-truth trajectory with --reference");
}

}  // namespace magmap
