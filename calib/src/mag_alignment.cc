// Magnetometer-to-gyro alignment by Gauss-Newton on SO(3) (model in
// mag_alignment.h).
#include "magmap/calib/mag_alignment.h"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

constexpr std::size_t kMinPairs = 20;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Exp of a rotation vector (rad) as a quaternion; the angle-axis form is
// exact, and below 1e-12 rad the identity (the axis is undefined there).
Eigen::Quaterniond ExpQ(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle));
}

// The gyro integrated to an orientation q_ref_body(t) at its sample times;
// relative rotations between two times are what the alignment uses (the
// reference frame and the drift of the cumulative product cancel).
class GyroTrack {
 public:
  GyroTrack(const std::vector<Vec3Sample>& gyro, const MagAlignmentOptions& o) : gyro_(gyro) {
    q_.reserve(gyro.size());
    omega_.reserve(gyro.size());
    gaps_.reserve(gyro.size());
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    int gaps = 0;
    for (std::size_t k = 0; k < gyro.size(); ++k) {
      q_.push_back(q);
      gaps_.push_back(gaps);
      // Rate over [t_k, t_k+1): sample k held (zero-order hold). That is
      // exact for a gyro that reports the mean rate of the interval starting
      // at its time stamp (tests/calib/calib_synth.h) and agrees with the
      // trapezoid rule to 0.002 deg on the simulator's dance, whose gyro
      // samples the instantaneous rate.
      const Eigen::Vector3d w = (gyro[k].v - o.gyro_bias_radps).cwiseQuotient(o.gyro_scale);
      if (k + 1 < gyro.size()) {
        const double dt = gyro[k + 1].t_s - gyro[k].t_s;
        if (!(dt > 0.0) || dt > o.max_gyro_gap_s) ++gaps;
        if (dt > 0.0) q = (q * ExpQ(w * dt)).normalized();
      }
      omega_.push_back(w);
    }
  }

  // Orientation at t, false outside the track.
  bool At(double t_s, Eigen::Quaterniond* q, std::size_t* index) const {
    if (gyro_.size() < 2 || t_s < gyro_.front().t_s || t_s > gyro_.back().t_s) return false;
    const auto it = std::upper_bound(gyro_.begin(), gyro_.end(), t_s,
                                     [](double t, const Vec3Sample& s) { return t < s.t_s; });
    const std::size_t k = static_cast<std::size_t>(it - gyro_.begin()) - 1;
    *q = (q_[k] * ExpQ(omega_[k] * (t_s - gyro_[k].t_s))).normalized();
    *index = k;
    return true;
  }
  // Gaps (or non-increasing times) between gyro samples ka and kb.
  int GapsBetween(std::size_t ka, std::size_t kb) const { return gaps_[kb] - gaps_[ka]; }

 private:
  const std::vector<Vec3Sample>& gyro_;
  std::vector<Eigen::Quaterniond> q_;
  std::vector<Eigen::Vector3d> omega_;
  std::vector<int> gaps_;
};

struct Pair {
  Eigen::Vector3d c_a, c_b;  // corrected field, magnetometer axes, uT
  Eigen::Matrix3d dr_t;      // dR_ab^T
};

// Sum over pairs of the Huber-weighted normal equations at R; returns the
// weighted sum of squared residuals.
double Normal(const std::vector<Pair>& pairs, const Eigen::Matrix3d& r, double delta,
              Eigen::Matrix3d* h, Eigen::Vector3d* g) {
  h->setZero();
  g->setZero();
  double ss = 0.0;
  for (const Pair& p : pairs) {
    const Eigen::Vector3d res = p.dr_t * r * p.c_a - r * p.c_b;
    const Eigen::Matrix3d j = r * Skew(p.c_b) - p.dr_t * r * Skew(p.c_a);
    const double n = res.norm();
    const double w = n <= delta ? 1.0 : delta / n;  // Huber weight (IRLS)
    *h += w * j.transpose() * j;
    *g += w * j.transpose() * res;
    ss += w * res.squaredNorm();
  }
  return ss;
}

double RmsComponent(const std::vector<Pair>& pairs, const Eigen::Matrix3d& r) {
  double ss = 0.0;
  for (const Pair& p : pairs) ss += (p.dr_t * r * p.c_a - r * p.c_b).squaredNorm();
  return std::sqrt(ss / (3.0 * static_cast<double>(pairs.size())));
}

}  // namespace

Eigen::Matrix3d OrthogonalFactor(const Eigen::Matrix3d& d) {
  // D = U Sigma V^T = (U Sigma U^T)(U V^T): S = U Sigma U^T, R = U V^T.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(d, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

MagAlignmentSummary AlignMagToGyro(const std::vector<Vec3Sample>& mag_corrected_uT,
                                   const std::vector<Vec3Sample>& gyro_radps,
                                   const MagAlignmentOptions& options) {
  MagAlignmentSummary s;
  const GyroTrack track(gyro_radps, options);

  // Sample-and-hold magnetometers repeat their last value between updates
  // (xio_fusion: 8 Hz of new data in a 100-Hz stream); a repeat is not a
  // measurement at its own time, so only the first of equal samples is kept.
  std::vector<const Vec3Sample*> mag;
  mag.reserve(mag_corrected_uT.size());
  for (const auto& m : mag_corrected_uT) {
    if (!m.v.allFinite()) continue;
    if (!mag.empty() && m.v == mag.back()->v) continue;
    mag.push_back(&m);
  }

  std::vector<Pair> pairs;
  std::size_t b = 0;
  for (std::size_t a = 0; a < mag.size(); ++a) {
    const double t_target = mag[a]->t_s + options.lag_s;
    b = std::max(b, a + 1);
    while (b < mag.size() && mag[b]->t_s < t_target) ++b;
    if (b >= mag.size()) break;
    // A pair much longer than the lag spans a gap in the magnetometer.
    if (mag[b]->t_s - mag[a]->t_s > 1.5 * options.lag_s) continue;
    Eigen::Quaterniond qa, qb;
    std::size_t ka = 0, kb = 0;
    if (!track.At(mag[a]->t_s, &qa, &ka) || !track.At(mag[b]->t_s, &qb, &kb)) continue;
    if (track.GapsBetween(ka, kb) > 0) continue;
    const Eigen::Quaterniond dq = qa.conjugate() * qb;
    if (Eigen::AngleAxisd(dq).angle() < options.min_rotation_rad) continue;
    pairs.push_back({mag[a]->v, mag[b]->v, dq.toRotationMatrix().transpose()});
  }
  s.pairs = pairs.size();
  if (pairs.size() < kMinPairs) {
    s.message = fmt::format(
        "only {} sample pairs turned by more than {:.0f} deg in {:.1f} s (needs {}): turn the "
        "device steadily about several axes while the gyro and magnetometer record",
        pairs.size(), RadToDeg(options.min_rotation_rad), options.lag_s, kMinPairs);
    return s;
  }

  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  s.residual_rms_unaligned_uT = RmsComponent(pairs, r);
  // Huber scale: noise sits in the quadratic part, gross outliers (a magnet
  // passing, a gyro saturating) are down-weighted. The residual norm of a
  // pair has 3 components, hence sqrt(3).
  auto huber = [&](double rms) {
    return options.huber_delta_uT > 0.0 ? options.huber_delta_uT
                                        : std::max(0.1, 3.0 * std::sqrt(3.0) * rms);
  };
  Eigen::Matrix3d h;
  Eigen::Vector3d g;
  // Two rounds: the Huber scale from the unaligned residuals (which hold
  // the misalignment), then from the aligned ones.
  for (int round = 0; round < 2; ++round) {
    const double delta = huber(RmsComponent(pairs, r));
    for (int it = 0; it < options.max_iterations; ++it) {
      Normal(pairs, r, delta, &h, &g);
      const Eigen::Vector3d step = -h.ldlt().solve(g);
      if (!step.allFinite()) break;
      r = r * ExpQ(step).toRotationMatrix();
      ++s.iterations;
      if (step.norm() < 1e-10) break;
    }
  }
  // Re-orthonormalise (round-off of repeated products).
  r = OrthogonalFactor(r);
  const double delta = huber(RmsComponent(pairs, r));
  const double ss = Normal(pairs, r, delta, &h, &g);
  const double dof = 3.0 * static_cast<double>(pairs.size()) - 3.0;
  // Each sample is the a of one pair and the b of another, so neighbouring
  // residuals are correlated; doubling the variance covers that (the
  // correlation of two pairs sharing one sample is at most 1/2).
  const double sigma2 = 2.0 * ss / dof;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(h);
  if (lu.rank() < 3) {
    s.std_rad = Eigen::Vector3d::Constant(INFINITY);
  } else {
    s.std_rad = (sigma2 * lu.inverse()).diagonal().cwiseMax(0.0).cwiseSqrt();
  }
  const Eigen::AngleAxisd aa(r);
  s.r_body_mag = r;
  s.angle_rad = aa.angle();
  s.rotation_vector_rad = aa.angle() * aa.axis();
  s.residual_rms_uT = RmsComponent(pairs, r);
  s.ok = true;
  s.message = fmt::format(
      "magnetometer aligned to the gyro from {} sample pairs: {:.2f} deg (1-sigma {:.2f} deg "
      "worst axis), pair residual {:.3f} uT RMS (unaligned {:.3f})",
      s.pairs, RadToDeg(s.angle_rad), RadToDeg(s.std_rad.maxCoeff()),
      s.residual_rms_uT, s.residual_rms_unaligned_uT);
  return s;
}

}  // namespace magmap
