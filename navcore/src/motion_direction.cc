#include "magmap/navcore/motion_direction.h"

#include <cmath>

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

MotionDirectionClassifier::MotionDirectionClassifier(const MotionDirectionOptions& options)
    : options_(options) {}

MotionDirection MotionDirectionClassifier::Classify(const std::vector<double>& vertical,
                                                    const std::vector<double>& forward,
                                                    const std::vector<double>& left) {
  const std::size_t n = std::min(vertical.size(), std::min(forward.size(), left.size()));
  if (n < 4) return MotionDirection::kForward;
  double mv = 0, mf = 0, ml = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mv += vertical[i];
    mf += forward[i];
    ml += left[i];
  }
  mv /= n;
  mf /= n;
  ml /= n;
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  double vv = 0, hh = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = vertical[i] - mv;
    const double f = forward[i] - mf;
    const double l = left[i] - ml;
    d += v * Eigen::Vector2d(f, l);
    vv += v * v;
    hh += f * f + l * l;
  }
  const double norm = std::sqrt(vv * hh);
  const double corr = norm > 0.0 ? d.norm() / norm : 0.0;
  if (corr < options_.min_correlation) return MotionDirection::kForward;
  const Eigen::Vector2d u = d.normalized();

  if (learned_ < options_.learn_steps) {
    reference_ += u;
    ++learned_;
    return MotionDirection::kForward;
  }
  const Eigen::Vector2d r = reference_.normalized();
  // Signed angle from r to u; positive toward the left axis.
  const double angle_deg = RadToDeg(std::atan2(r.x() * u.y() - r.y() * u.x(), r.dot(u)));
  MotionDirection out = MotionDirection::kForward;
  if (std::abs(std::abs(angle_deg) - 180.0) < options_.backward_sector_deg) {
    out = MotionDirection::kBackward;
  } else if (std::abs(angle_deg - 90.0) < options_.side_sector_deg) {
    out = MotionDirection::kLeft;
  } else if (std::abs(angle_deg + 90.0) < options_.side_sector_deg) {
    out = MotionDirection::kRight;
  }
  if (out == MotionDirection::kForward) reference_ = 0.95 * reference_.normalized() + 0.05 * u;
  return out;
}

}  // namespace magmap
