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
// The horizontal acceleration need not be in phase with the vertical one
// (an inverted-pendulum trunk has them in quadrature: the covariance of the
// two is then ~0), so v enters as a complex signal: v and its quadrature
// v_q (dv/dt scaled to v's RMS, a quarter period ahead at the step
// frequency) give a 2x2 matrix M = sum_t h(t) [v(t), v_q(t)] and
//   d = M rho / sqrt(sum v^2 sum |h|^2),
// with rho the phase of a forward step (unit 2-vector), r the direction of
// a forward step in the body axes (unit 2-vector): the leading singular
// vectors of the sum of the first steps' normalised M. d is expressed along
// r and its left normal and divided by the forward steps' mean a = r.d (the
// "level"): (a, l) ~ (1, 0) forward, (-1, 0) backward, (0, +-1) side steps.
//
// The along component alone does not separate a side step from a backward
// one: besides the travel-locked push, the device sees body-locked motion
// locked to the step (trunk pitch swinging a hand-held phone fore and aft
// about the hip, about a third of the forward signature in the simulator's
// hand-held mount). It stays on the forward axis whichever way the walker
// goes, so a side step's a is not ~0 but negative, like a backward step's.
// The lateral axis tells them apart by the physics of the gait:
//  - walking forward or backward the weight shifts to the stance leg, the
//    trunk swings left, then right: the lateral motion reverses every step
//    (one cycle per stride), and its covariance with the step-rate vertical
//    changes sign from one step to the next, so over the two-step window l
//    ~ 0, and its two halves (one step each) have opposite signs;
//  - side-stepping the weight shifts along the travel at every step, in the
//    same direction (no hip swing reversal): the lateral axis carries the
//    travel push, l is large and both halves share its sign.
// So a step is: forward while a >= forward_min (the forward signature is
// there, whatever the lateral does: turns add lateral acceleration); else a
// side step when |l| >= side_min and either both halves of the window push
// the same way, each by at least side_min / 2 and neither quiet (a half
// without motion, the stand before the first backward step of a
// manoeuvre, is no evidence: counted as agreeing, it made that step a side
// step), or the
// lateral push outweighs the along one (|l| >= |a|: the first step after a
// turn on the spot, whose first half is the turn);
// else backward when a <= -backward_min; else forward (weak evidence).
//
// A step whose window's first half is quiet (a stand or a pause before
// it: the first step of a manoeuvre) is judged without the reversal test,
// on its own half alone, and a first side step then looks like a first
// backward step (both push along -r and sideways; demo route: the first
// side step after a backward stretch and a 1.2-s pause, (a, l) = (-0.71,
// 0.37), the first backward step after a stand (-1.05, 0.39)). The next
// step's window holds it and the step after: a side stretch shows no
// reversal there, a backward one does. So such a step is provisional, and
// when the next step is a side step by the reversal test, the previous
// one is revised to that side (RevisedPrevious; the navigator moves its
// position then, one step late).
//
// r, rho and the level are learnt from the walk itself (most steps are
// forward): the first steps set them, then they follow the steps whose
// signature lies within 45 degrees of r (a slow change of carriage). A run
// of non-forward steps longer than any real side-step or backward manoeuvre
// (relearn_after_steps) means the device moved in the hand: the classifier
// learns r afresh from the next steps.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magmap {

enum class MotionDirection { kForward = 0, kBackward = 1, kLeft = 2, kRight = 3 };
const char* MotionDirectionName(MotionDirection d);  // "forward", "backward", "left", "right"
// Offset (rad) of the motion from the body's forward azimuth: 0, pi, -pi/2, +pi/2.
double MotionDirectionOffset(MotionDirection d);

struct MotionDirectionOptions {
  int learn_steps = 6;               // steps assumed forward to learn r (at least)
  double learn_consistency = 0.7;    // resultant / count of the unit M that ends learning
  double min_correlation = 0.15;     // |d| / (sigma_v sigma_h n): below it, forward
  // Thresholds on (a, l), in units of the forward steps' level (see above).
  double forward_min = 0.5;          // a at or above: forward
  double side_min = 0.3;             // |l| at or above (and no reversal): side step
  double backward_min = 0.3;         // a at or below -this: backward
  // A half of the window whose sqrt(sum v^2 sum |h|^2) is below this
  // fraction of the other half's is quiet (a stand): no evidence that the
  // halves push the same way.
  double quiet_half_fraction = 0.25;
  double track_gain = 0.05;          // per-step weight of a forward step in r, rho, level
  int relearn_after_steps = 40;      // consecutive non-forward steps: learn r again
};

class MotionDirectionClassifier {
 public:
  explicit MotionDirectionClassifier(const MotionDirectionOptions& options = {});

  // Classifies one step from the level-frame accelerations of its window
  // (about two steps, ending at the step): vertical v (m/s^2, up) and
  // horizontal components along the body's forward and left axes.
  MotionDirection Classify(const std::vector<double>& vertical,
                           const std::vector<double>& forward,
                           const std::vector<double>& left);

  // After Classify: whether the step before this one, classified without
  // the reversal test (a quiet first half), is revised, and to what.
  bool RevisedPrevious(MotionDirection* previous) const {
    if (revised_) *previous = revised_dir_;
    return revised_;
  }

  const Eigen::Vector2d& reference() const { return reference_; }
  // The forward steps' mean correlation along r (0 before learning ends).
  double level() const { return level_; }

 private:
  // r and rho from the leading singular pair of m, r's sign kept.
  void SetReferenceFrom(const Eigen::Matrix2d& m);

  MotionDirectionOptions options_;
  Eigen::Vector2d reference_ = Eigen::Vector2d::Zero();  // (forward, left) of a forward step
  Eigen::Vector2d phase_ = Eigen::Vector2d::UnitX();      // (in-phase, quadrature) weights
  Eigen::Matrix2d learn_sum_ = Eigen::Matrix2d::Zero();   // sum (then average) of M / |M|
  Eigen::Matrix2d corr_sum_ = Eigen::Matrix2d::Zero();    // sum of M / norm while learning
  double level_ = 0.0;
  bool learning_ = true;
  int learned_ = 0;            // steps seen while learning
  double learn_weight_ = 0.0;  // of the sliding sums
  int nonforward_run_ = 0;  // consecutive non-forward steps
  // The last step was non-forward with a quiet first half (provisional),
  // its class; whether this step revised it, and to what.
  bool provisional_ = false;
  MotionDirection provisional_dir_ = MotionDirection::kForward;
  bool revised_ = false;
  MotionDirection revised_dir_ = MotionDirection::kForward;
};

}  // namespace magmap
