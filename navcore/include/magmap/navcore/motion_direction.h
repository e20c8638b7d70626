// Motion direction of a step relative to the body: forward, backward, or a
// side step left or right.
//
// The classic design's observation (Ladetto et al., "Digital magnetic
// compass and gyroscope for dismounted soldier position and navigation",
// NATO RTO-MP-083, 2002): the horizontal acceleration of the trunk is tied
// in phase to the vertical one, braking at each foot contact, so the
// covariance of the vertical acceleration with the horizontal acceleration
// points along the direction of travel, and turns over when the walker steps
// backward. For a step window:
//   d = sum_t (v(t) - mean v) * h(t)      (2-vector, in the body's
//                                          horizontal forward/left axes)
// Its direction relative to the walker's usual forward step, r, classifies
// the step: angle(d, r) ~ 0 forward, ~ 180 backward, ~ +-90 left/right.
// r is learnt from the walk itself (most steps are forward): the first
// steps set it, forward-classified steps refine it, so the sign convention
// of the device and the carriage do not matter. Weak covariance (|d| small
// against the signal energy) defaults to forward.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magmap {

enum class MotionDirection { kForward = 0, kBackward = 1, kLeft = 2, kRight = 3 };
const char* MotionDirectionName(MotionDirection d);  // "forward", "backward", "left", "right"
// Offset (rad) of the motion from the body's forward azimuth: 0, pi, -pi/2, +pi/2.
double MotionDirectionOffset(MotionDirection d);

struct MotionDirectionOptions {
  int learn_steps = 6;               // steps assumed forward to learn r
  double min_correlation = 0.15;     // |d| / (sigma_v sigma_h n): below it, forward
  double side_sector_deg = 50.0;     // |angle - 90| below this -> side step
  double backward_sector_deg = 50.0; // |angle - 180| below this -> backward
};

class MotionDirectionClassifier {
 public:
  explicit MotionDirectionClassifier(const MotionDirectionOptions& options = {});

  // Classifies one step from the level-frame accelerations of its window:
  // vertical v (m/s^2, up) and horizontal components along the body's
  // forward and left axes.
  MotionDirection Classify(const std::vector<double>& vertical,
                           const std::vector<double>& forward,
                           const std::vector<double>& left);

  const Eigen::Vector2d& reference() const { return reference_; }

 private:
  MotionDirectionOptions options_;
  Eigen::Vector2d reference_ = Eigen::Vector2d::Zero();  // (forward, left) of a forward step
  int learned_ = 0;
};

}  // namespace magmap
