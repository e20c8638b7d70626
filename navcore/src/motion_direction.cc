// Motion-direction classifier (model and sources in motion_direction.h).
#include "magmap/navcore/motion_direction.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

#include "magmap/navcore/frames.h"

namespace magmap {

const char* MotionDirectionName(MotionDirection d) {
  switch (d) {
    case MotionDirection::kForward: return "forward";
    case MotionDirection::kBackward: return "backward";
    case MotionDirection::kLeft: return "left";
    case MotionDirection::kRight: return "right";
  }
  return "forward";
}

double MotionDirectionOffset(MotionDirection d) {
  switch (d) {
    case MotionDirection::kForward: return 0.0;
    case MotionDirection::kBackward: return kPi;
    case MotionDirection::kLeft: return -kPi / 2.0;   // azimuth grows clockwise
    case MotionDirection::kRight: return kPi / 2.0;
  }
  return 0.0;
}

namespace {

// M = sum h [v, v_q] over the samples [i0, i1) (each signal's mean over the
// span removed) and its normaliser sqrt(sum v^2 sum |h|^2).
struct PhaseCovariance {
  Eigen::Matrix2d M = Eigen::Matrix2d::Zero();  // rows forward/left, columns in-phase/quadrature
  double norm = 0.0;
};

PhaseCovariance Covariance(const std::vector<double>& v, const std::vector<double>& vq,
                           const std::vector<double>& f, const std::vector<double>& l,
                           std::size_t i0, std::size_t i1) {
  PhaseCovariance c;
  if (i1 < i0 + 2) return c;
  double mv = 0.0, mq = 0.0, mf = 0.0, ml = 0.0;
  for (std::size_t i = i0; i < i1; ++i) {
    mv += v[i];
    mq += vq[i];
    mf += f[i];
    ml += l[i];
  }
  const double k = 1.0 / static_cast<double>(i1 - i0);
  mv *= k;
  mq *= k;
  mf *= k;
  ml *= k;
  double vv = 0.0, hh = 0.0;
  for (std::size_t i = i0; i < i1; ++i) {
    const Eigen::Vector2d h(f[i] - mf, l[i] - ml);
    c.M.col(0) += (v[i] - mv) * h;
    c.M.col(1) += (vq[i] - mq) * h;
    vv += (v[i] - mv) * (v[i] - mv);
    hh += h.squaredNorm();
  }
  c.norm = std::sqrt(vv * hh);
  return c;
}

}  // namespace

MotionDirectionClassifier::MotionDirectionClassifier(const MotionDirectionOptions& options)
    : options_(options) {}

void MotionDirectionClassifier::SetReferenceFrom(const Eigen::Matrix2d& m) {
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector2d r = svd.matrixU().col(0), rho = svd.matrixV().col(0);
  if (r.dot(reference_) < 0.0) {  // singular pairs are defined up to a common sign
    r = -r;
    rho = -rho;
  }
  reference_ = r;
  phase_ = rho;
}

MotionDirection MotionDirectionClassifier::Classify(const std::vector<double>& vertical,
                                                    const std::vector<double>& forward,
                                                    const std::vector<double>& left) {
  // A provisional previous step is judged again by this one only.
  const bool was_provisional = provisional_;
  provisional_ = false;
  revised_ = false;
  const std::size_t n = std::min(vertical.size(), std::min(forward.size(), left.size()));
  if (n < 8) return MotionDirection::kForward;
  // The quadrature of v: its derivative (central differences), scaled to
  // v's RMS, a quarter period ahead at the dominant (step) frequency.
  std::vector<double> vq(n, 0.0);
  double mv = 0.0;
  for (std::size_t i = 0; i < n; ++i) mv += vertical[i];
  mv /= static_cast<double>(n);
  double vv = 0.0, qq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < n ? i + 1 : i;
    vq[i] = (vertical[b] - vertical[a]) / static_cast<double>(b - a);
    vv += (vertical[i] - mv) * (vertical[i] - mv);
    qq += vq[i] * vq[i];
  }
  if (!(vv > 0.0) || !(qq > 0.0)) return MotionDirection::kForward;
  const double q_scale = std::sqrt(vv / qq);
  for (double& q : vq) q *= q_scale;
  const PhaseCovariance full = Covariance(vertical, vq, forward, left, 0, n);
  if (!(full.norm > 0.0) || full.M.norm() / full.norm < options_.min_correlation)
    return MotionDirection::kForward;

  if (learning_) {
    // Forward steps assumed: the dominant singular pair of the summed,
    // normalised M gives the direction (forward, left) and the phase of a
    // forward step. Learning ends once the last learn_steps steps agree (the
    // resultant of their unit M is at least learn_consistency of their
    // number: the first steps of a log, fidgeting or turning, may not), or
    // after 3 learn_steps.
    const double keep = learn_weight_ >= options_.learn_steps
                            ? (options_.learn_steps - 1.0) / options_.learn_steps
                            : 1.0;  // a sliding mean over learn_steps
    learn_sum_ = keep * learn_sum_ + full.M / full.M.norm();
    corr_sum_ = keep * corr_sum_ + full.M / full.norm;
    learn_weight_ = keep * learn_weight_ + 1.0;
    ++learned_;
    if (learned_ >= options_.learn_steps) {
      Eigen::JacobiSVD<Eigen::Matrix2d> svd(learn_sum_);
      if (svd.singularValues()(0) >= options_.learn_consistency * learn_weight_ ||
          learned_ >= 3 * options_.learn_steps) {
        learn_sum_ /= learn_weight_;
        reference_ = Eigen::Vector2d::Zero();
        SetReferenceFrom(learn_sum_);
        level_ = std::abs(reference_.dot(corr_sum_ * phase_)) / learn_weight_;
        learning_ = false;
      }
    }
    return MotionDirection::kForward;
  }
  // (a, l) of the whole window and of its halves (one step each), in units
  // of the level.
  const Eigen::Vector2d r = reference_;
  const Eigen::Vector2d r_left(-r.y(), r.x());
  const double level = std::max(level_, options_.min_correlation);
  const auto along_left = [&](const PhaseCovariance& c) {
    if (!(c.norm > 0.0)) return Eigen::Vector2d(0.0, 0.0);
    const Eigen::Vector2d m = c.M * phase_;
    const double k = 1.0 / (c.norm * level);
    return Eigen::Vector2d(k * r.dot(m), k * r_left.dot(m));
  };
  const Eigen::Vector2d d = along_left(full);
  const PhaseCovariance half1 = Covariance(vertical, vq, forward, left, 0, n / 2);
  const PhaseCovariance half2 = Covariance(vertical, vq, forward, left, n / 2, n);
  const double l1 = along_left(half1).y();
  const double l2 = along_left(half2).y();
  MotionDirection out = MotionDirection::kForward;
  // Both halves push the same way, each with motion of its own: a half
  // with a small share of the window's motion (the stand before the first
  // step of a manoeuvre) says nothing about a reversal, its normalised
  // correlation being that of the sensor noise (any sign, any size) or of
  // a stir (about 0).
  const double quiet = options_.quiet_half_fraction * std::max(half1.norm, half2.norm);
  const bool no_reversal = l1 * d.y() > 0.0 && l2 * d.y() > 0.0 &&
                           std::min(std::abs(l1), std::abs(l2)) >= 0.5 * options_.side_min &&
                           std::min(half1.norm, half2.norm) >= quiet;
  if (d.x() >= options_.forward_min) {
    out = MotionDirection::kForward;
  } else if (std::abs(d.y()) >= options_.side_min && (no_reversal || std::abs(d.y()) >= std::abs(d.x()))) {
    out = d.y() > 0.0 ? MotionDirection::kLeft : MotionDirection::kRight;
  } else if (d.x() <= -options_.backward_min) {
    out = MotionDirection::kBackward;
  }
  // The previous step, provisional, judged by this window (which holds it
  // as its first half): a side step by the reversal test makes it one.
  const bool side = out == MotionDirection::kLeft || out == MotionDirection::kRight;
  if (was_provisional && side && no_reversal && provisional_dir_ != out) {
    revised_ = true;
    revised_dir_ = out;
  }
  if (out != MotionDirection::kForward && half1.norm < quiet) {
    provisional_ = true;
    provisional_dir_ = out;
  }
  // Follow a slow change of carriage: steps within 45 degrees of r.
  if (d.x() > 0.0 && d.x() >= std::abs(d.y())) {
    const double g = options_.track_gain;
    learn_sum_ = (1.0 - g) * learn_sum_ + g * full.M / full.M.norm();
    SetReferenceFrom(learn_sum_);
    level_ = (1.0 - g) * level_ + g * level * d.x();
  }
  nonforward_run_ = out == MotionDirection::kForward ? 0 : nonforward_run_ + 1;
  if (nonforward_run_ >= options_.relearn_after_steps) {
    // Longer than any side-step or backward manoeuvre: the device has moved
    // in the hand; learn r again from the next steps.
    learning_ = true;
    learned_ = 0;
    learn_weight_ = 0.0;
    nonforward_run_ = 0;
    learn_sum_.setZero();
    corr_sum_.setZero();
  }
  return out;
}

}  // namespace magmap
