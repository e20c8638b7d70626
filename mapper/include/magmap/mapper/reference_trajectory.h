// Reference positions of a survey track: where the device was when each
// magnetometer sample was taken, and how well that is known.
//
// Three sources, in the order of preference (DESIGN.md, "Survey mode"):
//   trajectory  - a ground-truth trajectory (a dense reference stream: the
//                 simulator's truth, a Vicon track, a --reference CSV);
//                 positions interpolated linearly in time, sigma constant;
//   checkpoints - points passed at known times (IPIN POSI lines, ILC
//                 waypoints). Between two checkpoints the path is the
//                 step-and-gyro dead-reckoned shape, moved, turned and
//                 scaled so that it runs through both (a similarity
//                 transform per segment: it removes the heading offset,
//                 the mean drift and the step-length scale of the segment);
//                 without steps the segment is a straight line in time.
//                 sigma grows with the distance walked from the nearer
//                 checkpoint: sigma = sigma_cp + drift_frac * d;
//   gnss        - GNSS fixes (outdoors), interpolated, sigma from the
//                 receiver's reported accuracy.
// Samples farther in time from any reference than the source allows have no
// position and are not used (PositionEstimate::valid = false).
//
// All positions are east/north metres in the site's ENU frame (frames.h).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/attitude.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/step_detector.h"

namespace magmap {

enum class ReferenceKind { kAuto, kTrajectory, kCheckpoints, kGnss };
const char* ReferenceKindName(ReferenceKind k);  // "auto", "trajectory", "checkpoints", "gnss"
// Parses the names above; throws InputError naming `field` otherwise.
ReferenceKind ParseReferenceKind(const std::string& text, const std::string& field);

// The kind a log's own data supports best: a reference stream with a median
// interval of at most kTrajectoryMaxInterval_s is a trajectory, a sparser
// one checkpoints, none but GNSS fixes gnss. kAuto when the log has none.
ReferenceKind DetectReferenceKind(const SensorLog& log);
inline constexpr double kTrajectoryMaxInterval_s = 1.5;

struct ReferenceOptions {
  double trajectory_sigma_m = 0.05;     // ground truth (simulator, Vicon)
  double trajectory_max_gap_s = 2.0;    // interpolate only across shorter gaps
  double checkpoint_sigma_m = 0.3;      // how well a checkpoint was hit
  double checkpoint_drift_frac = 0.03;  // sigma growth per metre from the nearer checkpoint
  double checkpoint_max_gap_s = 300.0;  // longer segments are not interpolated
  double gnss_min_sigma_m = 2.0;
  double gnss_max_gap_s = 3.0;
  double gnss_max_accuracy_m = 30.0;    // fixes worse than this are not used
  // Dead reckoning between checkpoints.
  AttitudeOptions attitude;
  StepDetectorOptions steps;
  Eigen::Vector3d forward_axis_body = Eigen::Vector3d::Constant(NAN);   // NaN: from log.axes
  Eigen::Vector3d fallback_axis_body = Eigen::Vector3d::Constant(NAN);
};

// The default forward and fallback body axes of an axis convention (the
// navigator's choice: Android +y / -z, FLU +x / +z, FRD +x / -z; unknown:
// as Android).
void DefaultForwardAxes(AxisConvention axes, Eigen::Vector3d* forward_body,
                        Eigen::Vector3d* fallback_body);

struct PositionEstimate {
  bool valid = false;
  Eigen::Vector2d p_en_m = Eigen::Vector2d::Zero();
  double sigma_m = NAN;  // 1 sigma, each horizontal axis
  bool has_floor = false;
  int floor = 0;
};

// A time-ordered polyline of reference positions with their sigma.
class ReferenceTrajectory {
 public:
  ReferenceKind kind() const { return kind_; }
  bool empty() const { return t_s_.size() < 2; }
  std::size_t size() const { return t_s_.size(); }
  double t_begin_s() const { return t_s_.empty() ? NAN : t_s_.front(); }
  double t_end_s() const { return t_s_.empty() ? NAN : t_s_.back(); }

  // Position at time t (linear between the two surrounding points; invalid
  // outside [t_begin, t_end] and across a gap longer than the source's limit).
  PositionEstimate At(double t_s) const;
  // The points themselves (for the direction of travel and tests).
  const std::vector<double>& times() const { return t_s_; }
  const std::vector<Eigen::Vector2d>& positions() const { return p_en_m_; }

  // Builders (used by BuildReferenceTrajectory; public for tests).
  void Reserve(std::size_t n);
  void Add(double t_s, const Eigen::Vector2d& p_en_m, double sigma_m, bool has_floor, int floor);
  void SetKind(ReferenceKind k, double max_gap_s) {
    kind_ = k;
    max_gap_s_ = max_gap_s;
  }

 private:
  ReferenceKind kind_ = ReferenceKind::kAuto;
  double max_gap_s_ = 0.0;
  std::vector<double> t_s_;
  std::vector<Eigen::Vector2d> p_en_m_;
  std::vector<double> sigma_m_;
  std::vector<int> floor_;  // kNoFloor when unknown
};

// Builds the reference of a log. `kind` kAuto: DetectReferenceKind. Reference
// points with only lat/lon are converted through `enu` (InputError when
// enu is null then). Throws InputError when the log has no usable reference
// of that kind (fewer than two points, or no GNSS fix within the limits).
ReferenceTrajectory BuildReferenceTrajectory(const SensorLog& log, ReferenceKind kind,
                                             const LocalEnu* enu,
                                             const ReferenceOptions& options = {});

}  // namespace magmap
