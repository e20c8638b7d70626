// The simulated walker: a route turned into a smooth, exactly known motion of
// the device, p_enu_m(t) and R_enu_body(t), plus its step events and the
// times it passes the route's checkpoints.
//
// Kinematics. The route is a polyline (east, north per vertex, a floor per
// vertex). It is walked in legs from stop to stop; a vertex is a stop when it
// has a pause, when the step mode changes there, when the turn is sharper
// than `max_smooth_turn_deg`, and at the ends. Inside a leg each corner is
// rounded by a turn whose heading follows the quintic smootherstep
// S(u) = 6u^5 - 15u^4 + 10u^3 (C2: heading rate and curvature are
// continuous), psi(s) = psi0 + Delta S((s - s0)/L_t), with L_t = v Delta /
// turn_rate, centred on the corner's bisector; its position is the integral
// of (sin psi, cos psi) ds by 12-point Gauss-Legendre quadrature. A vertex
// turning by less than `curve_vertex_deg` is taken as a sample of a smooth
// curve (a bend, an athletic track drawn as a polyline): its turn is spread
// over 90 % of the shorter adjacent segment, so the heading changes nearly
// continuously instead of in short bursts. At a stop
// the walker stands (pause), then turns on the spot (a pivot, smootherstep
// in heading at `pivot_rate_deg_s`), then walks on.
//
// Along a leg the arc length s(t) solves ds/dt = w(s) r(t): w(s) the speed
// of the segment (blended between segments over +-1 m, stairs slower,
// modulated by the walker's variability), r(t) a smootherstep ramp up and
// down over `ramp_s`, so speed and acceleration start and end at 0. The
// gait phase solves dphi/dt = f(s) (0.6 + 0.4 r(t)); a step event is each
// integer crossing of phi (even: right heel strike, odd: left). Both ODEs
// are integrated by RK4 on a 10 ms grid and then represented by quintic
// Hermite interpolation of (value, rate, acceleration) at the knots, so s(t)
// and phi(t) are C2 and evaluable at any t. The step frequency f comes from
// the segment speed v and the step-length model
//     L = k (a + b f) (1 + j),  v = L f
// (Weinberg-type linear frequency model, as used by Ladetto 2000, "On foot
// navigation: continuous step calibration using both complementary
// recursive prediction and adaptive Kalman filtering", ION GPS), k = 1
// forward, `backward_length_factor` or `side_length_factor` otherwise,
// f clamped to [freq_min_hz, freq_max_hz], j(s) a smooth personal variation
// (sum of three sinusoids in s, total relative std `variability`). Speed and
// frequency share j so step length follows the model.
//
// Per-step body motion, added in the travel frame (along, left, up) with an
// envelope e = r(t) (Zijlstra & Hof 2003, "Assessment of spatio-temporal
// gait parameters from trunk accelerations during human walking", Gait &
// Posture 18; inverted-pendulum trunk motion):
//   vertical  z = e A_v (-cos 2 pi phi - k2 cos 4 pi phi): lowest, and the
//             upward acceleration highest, at heel strike;
//   along     x = e A_ap sin 2 pi phi: slowest at mid-stance;
//   lateral   y = -e A_lat sin pi phi: toward the stance leg, one cycle per
//             stride (two steps);
//   pelvis    yaw = e A_yaw cos pi phi (stride rate: the hip swings forward
//             with its leg, so the angle has one cycle per two steps and the
//             yaw rate two peaks per stride), roll = -e A_roll sin pi phi,
//             pitch = e A_pitch sin 2 pi phi.
// Standing still is not frozen: a postural sway of a few millimetres and a
// few tenths of a degree (0.1..0.7 Hz sinusoids) is added at all times.
//
// Device. Frames: the facing frame F is FLU (x forward along the facing
// azimuth, y left, z up); R_enu_facing = Rz(pi/2 - psi_facing). The facing
// azimuth is the travel azimuth plus 0 (forward), pi (backward), +pi/2
// (left side steps: the walker travels to its left) or -pi/2 (right). The
// device sits at the lever arm `lever_m` (in F, rotated with the pelvis yaw)
// from the walker's reference point at `waist_height_m` above the floor, and
// R_enu_body = R_enu_facing Rz(yaw) Ry(-pitch) Rx(roll) R_mount R_axes, with
//   R_mount = Rz(-yaw_cw) Ry(-pitch_up) Rx(roll_right_down) from
//             MountOptions (yaw clockwise from the walking direction, pitch
//             nose up, roll right side down, all degrees);
//   R_axes  = identity for the waist unit (body FLU: x forward, y left, z up)
//             or the Android axes for the hand-held phone (x right, y toward
//             the top of the phone = forward, z out of the screen = up when
//             held flat): columns (0,-1,0), (1,0,0), (0,0,1).
//
// Derivatives. StateAt(t) differentiates the pose numerically with h = 1 ms:
// v = (p+ - p-) / 2h, a = (p+ - 2 p + p-) / h^2, omega_body = Log(R-^T R+) /
// 2h. The pose is C2, so the truncation error is h^2/12 |p''''| (4e-5 m/s^2
// for a 3 m/s^2 oscillation at 2 Hz) and the rounding error below 1e-5 m/s^2
// within 10 km: the accelerometer and the trajectory agree far below sensor
// noise. The route is walked in the tangent plane (see sensors.h for
// gravity).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/sensor_log.h"

namespace magmap::sim {

enum class StepMode { kForward, kBackward, kLeft, kRight };
const char* StepModeName(StepMode m);  // "forward", "backward", "left", "right"

struct FloorLevel {
  int id = 0;
  double height_m = 0.0;  // floor surface, ENU up at the origin
  std::string name;
};

struct RouteVertex {
  Eigen::Vector2d p_m = Eigen::Vector2d::Zero();  // east, north
  int floor = 0;
  double pause_s = 0.0;     // standing still on arrival
  bool checkpoint = false;  // a reference point when the walker passes it
  std::string label;
  // Properties of the segment from this vertex to the next:
  StepMode mode = StepMode::kForward;
  double speed_mps = 1.3;
  bool gnss = true;         // false: GNSS outage on this segment
};

struct RotationStep {
  Eigen::Vector3d axis_body = Eigen::Vector3d::UnitZ();  // unit vector, device axes
  double angle_rad = 0.0;
  double duration_s = 1.0;
  double pause_s = 0.0;  // still after the rotation
};

enum class RouteType { kWalk, kRotations };

struct RouteSpec {
  std::string name;
  RouteType type = RouteType::kWalk;
  double start_offset_s = 0.0;   // start after the site's start time
  double start_still_s = 10.0;   // standing at the start
  double end_still_s = 5.0;      // standing at the end
  // kWalk:
  std::vector<RouteVertex> vertices;
  // kRotations: the device is turned about its own axes at a fixed place.
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  int floor = 0;
  double initial_azimuth_rad = 0.0;
  bool gnss = true;
  std::vector<RotationStep> rotations;
};

struct GaitOptions {
  double step_length_a_m = 0.30;     // L = a + b f
  double step_length_b_m_s = 0.25;
  double freq_min_hz = 1.4;
  double freq_max_hz = 2.2;
  double variability = 0.04;         // relative std of speed / step length
  double backward_length_factor = 0.6;
  double side_length_factor = 0.5;
  double vertical_amplitude_m = 0.015;
  double vertical_harmonic = 0.25;   // k2
  double ap_amplitude_m = 0.012;
  double lateral_amplitude_m = 0.025;
  double yaw_amplitude_deg = 4.0;
  double pitch_amplitude_deg = 1.5;
  double roll_amplitude_deg = 2.0;
  double turn_rate_deg_s = 60.0;     // mean heading rate through a corner
  double max_smooth_turn_deg = 120.0;
  double curve_vertex_deg = 20.0;    // gentler vertices sample a curve (see above)
  double pivot_rate_deg_s = 90.0;
  double ramp_s = 1.2;               // start / stop ramp
  double stairs_speed_mps = 0.5;     // horizontal speed on stairs
  double sway_m = 0.003;             // postural sway
  double sway_deg = 0.3;
};

enum class MountType { kWaist, kHandheld };

struct MountOptions {
  MountType type = MountType::kWaist;
  double yaw_deg = 0.0;     // clockwise from the walking direction
  double pitch_deg = 0.0;   // nose up
  double roll_deg = 0.0;    // right side down
  double waist_height_m = 1.0;
  Eigen::Vector3d lever_m = Eigen::Vector3d(0.12, 0.0, 0.0);  // in the facing frame (FLU)
  double bounce_factor = 1.0;  // scales the per-step translations
  double yaw_factor = 1.0;     // scales the pelvis angles
};
// Defaults for a mount type (hand-held: pitched up 30 deg, 0.3 m ahead and
// above the waist, damped bounce and pelvis angles).
MountOptions DefaultMount(MountType type);
AxisConvention AxesOf(MountType type);
Eigen::Matrix3d AxesRotation(MountType type);  // R_facing-FLU_body for a level mount

// The device's pose at one instant and the walker's state.
struct Pose {
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_enu_body = Eigen::Matrix3d::Identity();
  double walk_azimuth_rad = 0.0;    // direction of travel (last one when standing)
  double facing_azimuth_rad = 0.0;  // where the walker faces
  double speed_mps = 0.0;           // along the path
  double floor_height_m = 0.0;      // height of the ground under the walker
  int floor = 0;                    // nearest floor level
  bool gnss_allowed = true;         // not on a flagged segment
  bool walking = false;
  StepMode mode = StepMode::kForward;
};

// Pose plus its derivatives (StateAt).
struct KinematicState {
  double t_s = 0.0;
  Pose pose;
  Eigen::Vector3d vel_enu_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d acc_enu_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_body_radps = Eigen::Vector3d::Zero();  // of body w.r.t. ENU
};

struct StepEvent {
  double t_s = 0.0;          // heel strike
  double length_m = 0.0;     // path distance since the previous event (or the leg start)
  StepMode mode = StepMode::kForward;
  double azimuth_rad = 0.0;  // travel direction at the event
  bool left_foot = false;
  double frequency_hz = 0.0; // gait phase rate at the event
};

struct Checkpoint {
  double t_s = 0.0;
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();  // the device's true position
  int floor = 0;
  std::string label;
};

class Trajectory {
 public:
  // Builds the motion. Throws InputError (field "routes.<name>") when the
  // route cannot be walked (fewer than two distinct vertices, a zero-length
  // segment, a non-positive speed, an unknown floor).
  static Trajectory Build(const RouteSpec& route, const std::vector<FloorLevel>& floors,
                          const GaitOptions& gait, const MountOptions& mount,
                          std::uint64_t seed);

  double duration_s() const { return duration_s_; }
  // Pose at any t (before 0 and after the end: standing at the ends).
  Pose PoseAt(double t_s) const;
  // Pose with velocity, acceleration and angular rate (see the file comment).
  KinematicState StateAt(double t_s) const;

  const std::vector<StepEvent>& steps() const { return steps_; }
  const std::vector<Checkpoint>& checkpoints() const { return checkpoints_; }
  double path_length_m() const { return path_length_m_; }
  const MountOptions& mount() const { return mount_; }

  struct Leg;
  struct Entry;
  Trajectory();
  ~Trajectory();
  Trajectory(Trajectory&&) noexcept;
  Trajectory& operator=(Trajectory&&) noexcept;
  Trajectory(const Trajectory&);
  Trajectory& operator=(const Trajectory&);

 private:
  RouteType type_ = RouteType::kWalk;
  GaitOptions gait_;
  MountOptions mount_;
  std::vector<FloorLevel> floors_;
  Eigen::Matrix3d R_mount_axes_ = Eigen::Matrix3d::Identity();  // R_mount R_axes
  std::vector<Leg> legs_;
  std::vector<Entry> entries_;
  double duration_s_ = 0.0;
  double path_length_m_ = 0.0;
  std::vector<StepEvent> steps_;
  std::vector<Checkpoint> checkpoints_;
  // Postural sway: phases and frequencies (seeded).
  double sway_phase_[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  // Rotation route.
  Eigen::Vector3d rot_p_enu_m_ = Eigen::Vector3d::Zero();
  double rot_azimuth_rad_ = 0.0;
  int rot_floor_ = 0;
  bool rot_gnss_ = true;

  int NearestFloor(double height_m) const;
  void SwayAt(double t_s, Eigen::Vector3d* dp_m, Eigen::Vector3d* angles_rad) const;
  Pose LegPose(const Leg& leg, double tau_s) const;
};

}  // namespace magmap::sim
