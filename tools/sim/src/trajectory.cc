// The simulated walker (model and sources in trajectory.h).
#include "magmap/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/sim/random.h"

namespace magmap::sim {
namespace {

// Quintic smootherstep on [0, 1] (clamped) and its integral from 0.
double Smooth(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (u * (6.0 * u - 15.0) + 10.0);
}
double SmoothRate(double u) {  // dS/du
  if (u <= 0.0 || u >= 1.0) return 0.0;
  return 30.0 * u * u * (u - 1.0) * (u - 1.0);
}
double SmoothIntegral(double u) {  // int_0^u S = u^6 - 3u^5 + 2.5u^4
  u = std::clamp(u, 0.0, 1.0);
  const double u4 = u * u * u * u;
  return u4 * (u * u - 3.0 * u + 2.5);
}

// A trapezoid-like profile on [0, 1] rising from 0 to 1 with slope ramps of
// width eps at both ends (C2): the normalised integral of the ramp r(u).
double RampProfile(double u, double eps) {
  u = std::clamp(u, 0.0, 1.0);
  double area;
  if (u < eps) {
    area = eps * SmoothIntegral(u / eps);
  } else if (u > 1.0 - eps) {
    area = (1.0 - eps) - eps * SmoothIntegral((1.0 - u) / eps);
  } else {
    area = 0.5 * eps + (u - eps);
  }
  return area / (1.0 - eps);
}

Eigen::Matrix3d Rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d Ry(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rx(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
// R_enu_facing for a facing azimuth (clockwise from north).
Eigen::Matrix3d EnuFromFacing(double azimuth_rad) { return Rz(0.5 * kPi - azimuth_rad); }

// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n; Press et al.,
// Numerical Recipes, 3rd ed., sect. 4.6).
struct GaussLegendre {
  static constexpr int kN = 12;
  double x[kN], w[kN];
  GaussLegendre() {
    for (int i = 0; i < kN; ++i) {
      double z = std::cos(kPi * (i + 0.75) / (kN + 0.5));
      double pp = 1.0;
      for (int it = 0; it < 100; ++it) {
        double p1 = 1.0, p2 = 0.0;
        for (int j = 1; j <= kN; ++j) {
          const double p3 = p2;
          p2 = p1;
          p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
        }
        pp = kN * (z * p1 - p2) / (z * z - 1.0);
        const double dz = p1 / pp;
        z -= dz;
        if (std::abs(dz) < 1e-15) break;
      }
      x[i] = z;
      w[i] = 2.0 / ((1.0 - z * z) * pp * pp);
    }
  }
};
const GaussLegendre& Gl() {
  static const GaussLegendre gl;
  return gl;
}

// Displacement (east, north) over the first u metres of a turn of length L
// starting at azimuth psi0 and turning by dpsi.
Eigen::Vector2d TurnChord(double psi0, double dpsi, double len, double u) {
  const GaussLegendre& gl = Gl();
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (int i = 0; i < GaussLegendre::kN; ++i) {
    const double x = 0.5 * u * (1.0 + gl.x[i]);
    const double psi = psi0 + dpsi * Smooth(x / len);
    c += gl.w[i] * Eigen::Vector2d(std::sin(psi), std::cos(psi));
  }
  return 0.5 * u * c;
}

struct PathElement {
  double s0 = 0.0;
  double len = 0.0;
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  double psi0 = 0.0;
  double dpsi = 0.0;  // 0: a straight line
};

double ModeOffset(StepMode m) {
  switch (m) {
    case StepMode::kForward: return 0.0;
    case StepMode::kBackward: return kPi;
    case StepMode::kLeft: return 0.5 * kPi;   // travels to its left
    case StepMode::kRight: return -0.5 * kPi;
  }
  return 0.0;
}

// Step frequency for a speed: k b f^2 + k a f - v = 0, clamped.
double FreqForSpeed(double v, double k, const GaitOptions& g) {
  const double a = k * g.step_length_a_m, b = k * g.step_length_b_m_s;
  double f = b > 1e-9 ? (-a + std::sqrt(a * a + 4.0 * b * v)) / (2.0 * b) : v / a;
  return std::clamp(f, g.freq_min_hz, g.freq_max_hz);
}

}  // namespace

const char* StepModeName(StepMode m) {
  switch (m) {
    case StepMode::kForward: return "forward";
    case StepMode::kBackward: return "backward";
    case StepMode::kLeft: return "left";
    case StepMode::kRight: return "right";
  }
  return "forward";
}

MountOptions DefaultMount(MountType type) {
  MountOptions m;
  m.type = type;
  if (type == MountType::kHandheld) {
    m.pitch_deg = 30.0;
    m.lever_m = Eigen::Vector3d(0.30, -0.05, 0.30);
    m.bounce_factor = 0.8;
    m.yaw_factor = 0.4;
  }
  return m;
}

AxisConvention AxesOf(MountType type) {
  return type == MountType::kHandheld ? AxisConvention::kAndroid : AxisConvention::kFlu;
}

Eigen::Matrix3d AxesRotation(MountType type) {
  if (type == MountType::kWaist) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d r;  // columns: Android x (right), y (forward), z (up) in FLU
  r.col(0) << 0.0, -1.0, 0.0;
  r.col(1) << 1.0, 0.0, 0.0;
  r.col(2) << 0.0, 0.0, 1.0;
  return r;
}

struct Trajectory::Leg {
  double t0 = 0.0, T = 0.0, T_r = 1.0;
  double D = 0.0;
  std::vector<PathElement> path;
  StepMode mode = StepMode::kForward;
  double length_factor = 1.0;
  std::vector<double> vs;     // arc length where each vertex is passed
  std::vector<double> vh;     // floor height at each vertex
  std::vector<double> speed;  // per segment
  std::vector<char> gnss;     // per segment
  double j_amp[3] = {0, 0, 0}, j_k[3] = {0, 0, 0}, j_ph[3] = {0, 0, 0};
  // Amplitudes (m, rad) for this leg.
  double a_v = 0, a_ap = 0, a_lat = 0, a_yaw = 0, a_pitch = 0, a_roll = 0, k2 = 0;
  // ODE tables on the knots t0 + k dt.
  double dt = 0.01;
  double phi0 = 0.0;
  std::vector<double> s, sd, sdd, ph, phd, phdd;

  double Ramp(double tau) const {
    if (tau <= T_r) return Smooth(tau / T_r);
    if (tau >= T - T_r) return Smooth((T - tau) / T_r);
    return 1.0;
  }
  double RampRate(double tau) const {
    if (tau <= T_r) return SmoothRate(tau / T_r) / T_r;
    if (tau >= T - T_r) return -SmoothRate((T - tau) / T_r) / T_r;
    return 0.0;
  }
  int Segment(double sv) const {
    auto it = std::upper_bound(vs.begin(), vs.end(), sv);
    int i = static_cast<int>(it - vs.begin()) - 1;
    return std::clamp(i, 0, static_cast<int>(speed.size()) - 1);
  }
  double Jitter(double sv) const {
    double j = 0.0;
    for (int m = 0; m < 3; ++m) j += j_amp[m] * std::sin(j_k[m] * sv + j_ph[m]);
    return j;
  }
  // Segment speed blended across vertices over +-1 m.
  double BaseSpeed(double sv) const {
    const int i = Segment(sv);
    double w = speed[i];
    for (int k : {i, i + 1}) {
      if (k <= 0 || k >= static_cast<int>(speed.size())) continue;
      const double b = std::min({1.0, 0.4 * (vs[k] - vs[k - 1]), 0.4 * (vs[k + 1] - vs[k])});
      const double u = (sv - vs[k] + b) / (2.0 * b);
      if (u <= 0.0 || u >= 1.0) continue;
      // Replace the step at vs[k] by a smootherstep.
      const double lo = speed[k - 1], hi = speed[k];
      w = lo + (hi - lo) * Smooth(u);
    }
    return w;
  }
  double Speed(double sv) const { return BaseSpeed(sv) * (1.0 + Jitter(sv)); }
  double Freq(double sv, const GaitOptions& g) const {
    const double vb = BaseSpeed(sv);
    const double f = FreqForSpeed(vb, length_factor, g);
    const double len = vb / f;
    const double share = len / (len + length_factor * g.step_length_b_m_s * f);
    return f * (1.0 + share * Jitter(sv));
  }
  double FloorHeight(double sv) const {
    const int i = Segment(sv);
    if (vh[i] == vh[i + 1]) return vh[i];
    return vh[i] + (vh[i + 1] - vh[i]) * RampProfile((sv - vs[i]) / (vs[i + 1] - vs[i]), 0.15);
  }
  void EvalPath(double sv, Eigen::Vector2d* p, double* psi) const {
    sv = std::clamp(sv, 0.0, D);
    auto it = std::upper_bound(path.begin(), path.end(), sv,
                               [](double x, const PathElement& e) { return x < e.s0; });
    const PathElement& e = *(it == path.begin() ? it : it - 1);
    const double u = std::clamp(sv - e.s0, 0.0, e.len);
    if (e.dpsi == 0.0) {
      *psi = e.psi0;
      *p = e.start + u * Eigen::Vector2d(std::sin(e.psi0), std::cos(e.psi0));
    } else {
      *psi = e.psi0 + e.dpsi * Smooth(u / e.len);
      *p = e.start + TurnChord(e.psi0, e.dpsi, e.len, u);
    }
  }
  // Quintic Hermite interpolation of a tabled function at leg time tau.
  double Interp(const std::vector<double>& y, const std::vector<double>& yd,
                const std::vector<double>& ydd, double tau, double* rate) const {
    const int n = static_cast<int>(y.size()) - 1;
    tau = std::clamp(tau, 0.0, T);
    int k = std::min(n - 1, static_cast<int>(tau / dt));
    const double u = (tau - k * dt) / dt;
    const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
    const double h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5, h1 = u - 6 * u3 + 8 * u4 - 3 * u5,
                 h2 = 0.5 * (u2 - 3 * u3 + 3 * u4 - u5), h3 = 10 * u3 - 15 * u4 + 6 * u5,
                 h4 = -4 * u3 + 7 * u4 - 3 * u5, h5 = 0.5 * (u3 - 2 * u4 + u5);
    if (rate) {
      const double d0 = -30 * u2 + 60 * u3 - 30 * u4, d1 = 1 - 18 * u2 + 32 * u3 - 15 * u4,
                   d2 = 0.5 * (2 * u - 9 * u2 + 12 * u3 - 5 * u4), d3 = 30 * u2 - 60 * u3 + 30 * u4,
                   d4 = -12 * u2 + 28 * u3 - 15 * u4, d5 = 0.5 * (3 * u2 - 8 * u3 + 5 * u4);
      *rate = (d0 * y[k] + d1 * dt * yd[k] + d2 * dt * dt * ydd[k] + d3 * y[k + 1] +
               d4 * dt * yd[k + 1] + d5 * dt * dt * ydd[k + 1]) /
              dt;
    }
    return h0 * y[k] + h1 * dt * yd[k] + h2 * dt * dt * ydd[k] + h3 * y[k + 1] +
           h4 * dt * yd[k + 1] + h5 * dt * dt * ydd[k + 1];
  }
};

struct Trajectory::Entry {
  enum Kind { kStill, kPivot, kLeg, kRotate } kind = kStill;
  double t0 = 0.0, t1 = 0.0;
  int leg = -1;
  Eigen::Vector3d p_ref = Eigen::Vector3d::Zero();  // still / pivot: walker's reference point
  double psi_a = 0.0, psi_b = 0.0;                  // facing azimuths
  double walk_azimuth = 0.0;
  double floor_h = 0.0;
  bool gnss = true;
  StepMode mode = StepMode::kForward;
  Eigen::Matrix3d R_start = Eigen::Matrix3d::Identity();  // kRotate / kStill (rotations)
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double angle = 0.0;
};

Trajectory::Trajectory() = default;
Trajectory::~Trajectory() = default;
Trajectory::Trajectory(Trajectory&&) noexcept = default;
Trajectory& Trajectory::operator=(Trajectory&&) noexcept = default;
Trajectory::Trajectory(const Trajectory&) = default;
Trajectory& Trajectory::operator=(const Trajectory&) = default;

int Trajectory::NearestFloor(double height_m) const {
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (const FloorLevel& f : floors_) {
    const double d = std::abs(f.height_m - height_m);
    if (d < best_d) {
      best_d = d;
      best = f.id;
    }
  }
  return best;
}

void Trajectory::SwayAt(double t, Eigen::Vector3d* dp, Eigen::Vector3d* ang) const {
  const double a = gait_.sway_m, w = 2.0 * kPi;
  const double* ph = sway_phase_;
  *dp = Eigen::Vector3d(
      a * (0.6 * std::sin(w * 0.23 * t + ph[0]) + 0.4 * std::sin(w * 0.61 * t + ph[1])),
      a * (0.6 * std::sin(w * 0.19 * t + ph[2]) + 0.4 * std::sin(w * 0.53 * t + ph[3])),
      0.3 * a * std::sin(w * 0.37 * t + ph[4]));
  const double b = DegToRad(gait_.sway_deg);
  *ang = Eigen::Vector3d(b * std::sin(w * 0.17 * t + ph[5]),          // yaw
                         0.5 * b * std::sin(w * 0.29 * t + ph[6]),    // pitch
                         0.5 * b * std::sin(w * 0.41 * t + ph[7]));   // roll
}

Pose Trajectory::LegPose(const Leg& leg, double tau) const {
  Pose pose;
  double sdot = 0.0;
  const double sv = leg.Interp(leg.s, leg.sd, leg.sdd, tau, &sdot);
  const double phi = leg.Interp(leg.ph, leg.phd, leg.phdd, tau, nullptr);
  const double e = leg.Ramp(tau);
  Eigen::Vector2d p2;
  double psi_t;
  leg.EvalPath(sv, &p2, &psi_t);
  const double fh = leg.FloorHeight(sv);
  const double psi_f = psi_t + ModeOffset(leg.mode);
  // One sine/cosine pair of pi phi gives the step-rate harmonics by the
  // double-angle identities.
  const double sh = std::sin(kPi * phi), ch = std::cos(kPi * phi);
  const double s1 = 2.0 * sh * ch, c1 = 1.0 - 2.0 * sh * sh;  // sin, cos of 2 pi phi
  const double c2 = 2.0 * c1 * c1 - 1.0;                       // cos 4 pi phi
  const double bf = mount_.bounce_factor, yf = mount_.yaw_factor;
  const double along = e * bf * leg.a_ap * s1;
  const double lat = -e * bf * leg.a_lat * sh;
  const double vert = e * bf * leg.a_v * (-c1 - leg.k2 * c2);
  const double yaw = e * yf * leg.a_yaw * ch;
  const double pitch = e * yf * leg.a_pitch * s1;
  const double roll = -e * yf * leg.a_roll * sh;
  Eigen::Vector3d dp_sway, ang_sway;
  SwayAt(leg.t0 + tau, &dp_sway, &ang_sway);
  const Eigen::Vector2d t_hat(std::sin(psi_t), std::cos(psi_t));
  const Eigen::Vector2d l_hat(-std::cos(psi_t), std::sin(psi_t));
  const Eigen::Vector2d ref2 = p2 + along * t_hat + lat * l_hat;
  const Eigen::Vector3d ref(ref2.x(), ref2.y(), fh + mount_.waist_height_m + vert);
  const Eigen::Matrix3d R_pelvis = EnuFromFacing(psi_f) * Rz(yaw + ang_sway(0)) *
                                   Ry(-(pitch + ang_sway(1))) * Rx(roll + ang_sway(2));
  pose.p_enu_m = ref + R_pelvis * mount_.lever_m + dp_sway;
  pose.R_enu_body = R_pelvis * R_mount_axes_;
  pose.walk_azimuth_rad = Wrap2Pi(psi_t);
  pose.facing_azimuth_rad = Wrap2Pi(psi_f);
  pose.speed_mps = sdot;
  pose.floor_height_m = fh;
  pose.floor = NearestFloor(fh);
  pose.gnss_allowed = leg.gnss[leg.Segment(sv)] != 0;
  pose.walking = tau > 0.0 && tau < leg.T;
  pose.mode = leg.mode;
  return pose;
}

Pose Trajectory::PoseAt(double t) const {
  MAGMAP_CHECK(!entries_.empty(), "trajectory not built");
  auto it = std::upper_bound(entries_.begin(), entries_.end(), t,
                             [](double x, const Entry& en) { return x < en.t0; });
  const Entry& en = *(it == entries_.begin() ? it : it - 1);
  if (en.kind == Entry::kLeg) return LegPose(legs_[en.leg], t - en.t0);
  Eigen::Vector3d dp_sway, ang_sway;
  SwayAt(t, &dp_sway, &ang_sway);
  Pose pose;
  if (en.kind == Entry::kRotate || type_ == RouteType::kRotations) {
    Eigen::Matrix3d R = en.R_start;
    if (en.kind == Entry::kRotate) {
      const double u = (t - en.t0) / (en.t1 - en.t0);
      R = R * Eigen::AngleAxisd(en.angle * Smooth(u), en.axis).toRotationMatrix();
    }
    const Eigen::Matrix3d R_sway = EnuFromFacing(rot_azimuth_rad_) * Rz(ang_sway(0)) *
                                   Ry(-ang_sway(1)) * Rx(ang_sway(2)) *
                                   EnuFromFacing(rot_azimuth_rad_).transpose();
    pose.p_enu_m = rot_p_enu_m_ + dp_sway;
    pose.R_enu_body = R_sway * R;
    pose.walk_azimuth_rad = Wrap2Pi(rot_azimuth_rad_);
    pose.facing_azimuth_rad = Wrap2Pi(rot_azimuth_rad_);
    pose.floor_height_m = en.floor_h;
    pose.floor = rot_floor_;
    pose.gnss_allowed = rot_gnss_;
    return pose;
  }
  double psi_f = en.psi_a;
  if (en.kind == Entry::kPivot) {
    const double u = (t - en.t0) / (en.t1 - en.t0);
    psi_f = en.psi_a + (en.psi_b - en.psi_a) * Smooth(u);
  }
  const Eigen::Matrix3d R_pelvis =
      EnuFromFacing(psi_f) * Rz(ang_sway(0)) * Ry(-ang_sway(1)) * Rx(ang_sway(2));
  pose.p_enu_m = en.p_ref + R_pelvis * mount_.lever_m + dp_sway;
  pose.R_enu_body = R_pelvis * R_mount_axes_;
  pose.walk_azimuth_rad = Wrap2Pi(en.walk_azimuth);
  pose.facing_azimuth_rad = Wrap2Pi(psi_f);
  pose.floor_height_m = en.floor_h;
  pose.floor = NearestFloor(en.floor_h);
  pose.gnss_allowed = en.gnss;
  pose.mode = en.mode;
  return pose;
}

KinematicState Trajectory::StateAt(double t) const {
  constexpr double kH_s = 1e-3;  // differentiation step (see the file comment)
  KinematicState k;
  k.t_s = t;
  k.pose = PoseAt(t);
  const Pose pm = PoseAt(t - kH_s);
  const Pose pp = PoseAt(t + kH_s);
  k.vel_enu_mps = (pp.p_enu_m - pm.p_enu_m) / (2.0 * kH_s);
  k.acc_enu_mps2 = (pp.p_enu_m - 2.0 * k.pose.p_enu_m + pm.p_enu_m) / (kH_s * kH_s);
  const Eigen::AngleAxisd d(Eigen::Quaterniond(pm.R_enu_body.transpose() * pp.R_enu_body));
  k.omega_body_radps = d.axis() * d.angle() / (2.0 * kH_s);
  return k;
}

Trajectory Trajectory::Build(const RouteSpec& route, const std::vector<FloorLevel>& floors,
                             const GaitOptions& gait, const MountOptions& mount,
                             std::uint64_t seed) {
  const std::string field = "routes." + route.name;
  Trajectory tr;
  tr.type_ = route.type;
  tr.gait_ = gait;
  tr.mount_ = mount;
  tr.floors_ = floors;
  if (tr.floors_.empty()) tr.floors_.push_back(FloorLevel{0, 0.0, "ground"});
  const Eigen::Matrix3d R_mount =
      Rz(-DegToRad(mount.yaw_deg)) * Ry(-DegToRad(mount.pitch_deg)) * Rx(DegToRad(mount.roll_deg));
  tr.R_mount_axes_ = R_mount * AxesRotation(mount.type);
  Rng rng(seed, "walker/" + route.name);
  for (double& p : tr.sway_phase_) p = rng.Uniform(0.0, 2.0 * kPi);

  auto floor_height = [&](int id) {
    for (const FloorLevel& f : tr.floors_)
      if (f.id == id) return f.height_m;
    throw InputError("", 0, field, "unknown floor " + std::to_string(id));
  };

  double t = 0.0;
  if (route.type == RouteType::kRotations) {
    const double fh = floor_height(route.floor);
    tr.rot_p_enu_m_ = Eigen::Vector3d(route.position_m.x(), route.position_m.y(),
                                      fh + mount.waist_height_m) +
                      EnuFromFacing(route.initial_azimuth_rad) * mount.lever_m;
    tr.rot_azimuth_rad_ = route.initial_azimuth_rad;
    tr.rot_floor_ = route.floor;
    tr.rot_gnss_ = route.gnss;
    Eigen::Matrix3d R = EnuFromFacing(route.initial_azimuth_rad) * tr.R_mount_axes_;
    auto still = [&](double dur) {
      if (dur <= 0.0) return;
      Entry en;
      en.kind = Entry::kStill;
      en.t0 = t;
      en.t1 = t + dur;
      en.R_start = R;
      en.floor_h = fh;
      tr.entries_.push_back(en);
      t += dur;
    };
    still(std::max(route.start_still_s, 1e-3));
    for (const RotationStep& st : route.rotations) {
      if (!(st.duration_s > 0.0))
        throw InputError("", 0, field, "a rotation needs a positive duration_s");
      if (!(st.axis_body.norm() > 0.0)) throw InputError("", 0, field, "rotation axis is zero");
      Entry en;
      en.kind = Entry::kRotate;
      en.t0 = t;
      en.t1 = t + st.duration_s;
      en.R_start = R;
      en.axis = st.axis_body.normalized();
      en.angle = st.angle_rad;
      en.floor_h = fh;
      tr.entries_.push_back(en);
      t += st.duration_s;
      R = R * Eigen::AngleAxisd(en.angle, en.axis).toRotationMatrix();
      still(st.pause_s);
    }
    still(std::max(route.end_still_s, 1e-3));
    tr.duration_s_ = t;
    // The one checkpoint: the place, known from the start.
    tr.checkpoints_.push_back(Checkpoint{0.0, tr.PoseAt(0.0).p_enu_m, route.floor, "spot"});
    return tr;
  }

  // ---- walking route ----
  const std::vector<RouteVertex>& v = route.vertices;
  if (v.size() < 2) throw InputError("", 0, field, "a route needs at least two points");
  const std::size_t nseg = v.size() - 1;
  std::vector<double> seg_len(nseg), seg_psi(nseg);
  for (std::size_t k = 0; k < nseg; ++k) {
    const Eigen::Vector2d d = v[k + 1].p_m - v[k].p_m;
    seg_len[k] = d.norm();
    if (seg_len[k] < 0.01)
      throw InputError("", 0, field,
                       "points " + std::to_string(k) + " and " + std::to_string(k + 1) +
                           " are less than 1 cm apart");
    if (!(v[k].speed_mps > 0.0)) throw InputError("", 0, field, "speed must be positive");
    seg_psi[k] = std::atan2(d.x(), d.y());
  }
  for (const RouteVertex& rv : v) (void)floor_height(rv.floor);
  // Stops.
  std::vector<char> stop(v.size(), 0);
  stop.front() = stop.back() = 1;
  for (std::size_t k = 1; k + 1 < v.size(); ++k) {
    const double turn = std::abs(WrapPi(seg_psi[k] - seg_psi[k - 1]));
    if (v[k].pause_s > 0.0 || v[k].mode != v[k - 1].mode ||
        turn > DegToRad(gait.max_smooth_turn_deg))
      stop[k] = 1;
  }

  // vertex index -> time it is passed (filled per leg)
  std::vector<double> vertex_time(v.size(), 0.0);
  std::vector<int> vertex_leg(v.size(), -1);
  std::vector<double> vertex_s(v.size(), 0.0);
  double facing_prev = seg_psi[0] + ModeOffset(v[0].mode);
  double walk_prev = seg_psi[0];

  auto add_still = [&](double dur, const RouteVertex& at, double psi, double walk, bool gnss,
                       StepMode mode) {
    if (dur <= 0.0) return;
    Entry en;
    en.kind = Entry::kStill;
    en.t0 = t;
    en.t1 = t + dur;
    en.floor_h = floor_height(at.floor);
    en.p_ref = Eigen::Vector3d(at.p_m.x(), at.p_m.y(), en.floor_h + mount.waist_height_m);
    en.psi_a = en.psi_b = psi;
    en.walk_azimuth = walk;
    en.gnss = gnss;
    en.mode = mode;
    tr.entries_.push_back(en);
    t += dur;
  };

  add_still(std::max(route.start_still_s, 1e-3), v[0], facing_prev, walk_prev, v[0].gnss,
            v[0].mode);
  int phase_count = 0;
  std::size_t i0 = 0;
  while (i0 + 1 < v.size()) {
    std::size_t i1 = i0 + 1;
    while (!stop[i1]) ++i1;
    Leg leg;
    leg.mode = v[i0].mode;
    leg.length_factor = leg.mode == StepMode::kForward    ? 1.0
                        : leg.mode == StepMode::kBackward ? gait.backward_length_factor
                                                          : gait.side_length_factor;
    // Corners: turn length and entry distance.
    const std::size_t nv = i1 - i0 + 1;
    std::vector<double> turn_len(nv, 0.0), turn_d(nv, 0.0), turn_dpsi(nv, 0.0);
    std::vector<Eigen::Vector2d> turn_chord(nv, Eigen::Vector2d::Zero());
    for (std::size_t j = 1; j + 1 < nv; ++j) {
      const std::size_t k = i0 + j;
      const double dpsi = WrapPi(seg_psi[k] - seg_psi[k - 1]);
      if (std::abs(dpsi) < 1e-9) continue;
      const double v_turn = std::min(v[k - 1].speed_mps, v[k].speed_mps);
      double len = std::max(0.05, v_turn * std::abs(dpsi) / DegToRad(gait.turn_rate_deg_s));
      if (std::abs(dpsi) < DegToRad(gait.curve_vertex_deg))
        len = std::max(len, 0.9 * std::min(seg_len[k - 1], seg_len[k]));
      Eigen::Vector2d chord = TurnChord(seg_psi[k - 1], dpsi, len, len);
      const Eigen::Vector2d t0(std::sin(seg_psi[k - 1]), std::cos(seg_psi[k - 1]));
      const Eigen::Vector2d t1(std::sin(seg_psi[k]), std::cos(seg_psi[k]));
      double d = chord.norm() / (t0 + t1).norm();
      const double d_max = 0.45 * std::min(seg_len[k - 1], seg_len[k]);
      if (d > d_max) {
        len *= d_max / d;
        chord = TurnChord(seg_psi[k - 1], dpsi, len, len);
        d = chord.norm() / (t0 + t1).norm();
      }
      turn_len[j] = len;
      turn_d[j] = d;
      turn_dpsi[j] = dpsi;
      turn_chord[j] = chord;
    }
    Eigen::Vector2d cur = v[i0].p_m;
    double s = 0.0;
    leg.vs.push_back(0.0);
    for (std::size_t j = 0; j + 1 < nv; ++j) {
      const std::size_t k = i0 + j;
      const Eigen::Vector2d dir(std::sin(seg_psi[k]), std::cos(seg_psi[k]));
      const Eigen::Vector2d end = v[k + 1].p_m - turn_d[j + 1] * dir;
      const double len = std::max(0.0, (end - cur).dot(dir));
      leg.path.push_back(PathElement{s, len, cur, seg_psi[k], 0.0});
      s += len;
      cur = cur + len * dir;
      if (j + 2 < nv && turn_len[j + 1] > 0.0) {
        leg.path.push_back(
            PathElement{s, turn_len[j + 1], cur, seg_psi[k], turn_dpsi[j + 1]});
        leg.vs.push_back(s + 0.5 * turn_len[j + 1]);
        s += turn_len[j + 1];
        cur = cur + turn_chord[j + 1];
      } else {
        leg.vs.push_back(s);
      }
    }
    leg.D = s;
    leg.vs.back() = s;
    for (std::size_t j = 0; j < nv; ++j) leg.vh.push_back(floor_height(v[i0 + j].floor));
    for (std::size_t j = 0; j + 1 < nv; ++j) {
      double sp = v[i0 + j].speed_mps;
      if (v[i0 + j].floor != v[i0 + j + 1].floor) sp = std::min(sp, gait.stairs_speed_mps);
      leg.speed.push_back(sp);
      leg.gnss.push_back(v[i0 + j].gnss ? 1 : 0);
    }
    // Personal variation.
    const double lambdas_m[3] = {2.1, 6.7, 17.3};
    for (int m = 0; m < 3; ++m) {
      leg.j_amp[m] = gait.variability * std::sqrt(2.0 / 3.0);
      leg.j_k[m] = 2.0 * kPi / lambdas_m[m];
      leg.j_ph[m] = rng.Uniform(0.0, 2.0 * kPi);
    }
    // Amplitudes scaled by the leg's step length relative to 0.72 m.
    const double f_first = FreqForSpeed(leg.speed[0], leg.length_factor, gait);
    const double len_scale = std::clamp(leg.speed[0] / f_first / 0.72, 0.4, 1.5);
    const bool side = leg.mode == StepMode::kLeft || leg.mode == StepMode::kRight;
    const bool back = leg.mode == StepMode::kBackward;
    leg.a_v = gait.vertical_amplitude_m * len_scale * (side ? 0.7 : 1.0);
    leg.a_ap = gait.ap_amplitude_m * len_scale * (side ? 0.5 : back ? 0.8 : 1.0);
    leg.a_lat = gait.lateral_amplitude_m * (side ? 0.3 : back ? 0.8 : 1.0);
    leg.a_yaw = DegToRad(gait.yaw_amplitude_deg) * (side ? 0.3 : back ? 0.5 : 1.0);
    leg.a_pitch = DegToRad(gait.pitch_amplitude_deg);
    leg.a_roll = DegToRad(gait.roll_amplitude_deg);
    leg.k2 = gait.vertical_harmonic;
    // Timing: tau_D = int ds / w(s) (Simpson, 2 cm), then ramps.
    const int nq = std::max(2, static_cast<int>(std::ceil(leg.D / 0.02)) * 2);
    double tau_d = 0.0;
    for (int q = 0; q <= nq; ++q) {
      const double wq = (q == 0 || q == nq) ? 1.0 : (q % 2 ? 4.0 : 2.0);
      tau_d += wq / leg.Speed(leg.D * q / nq);
    }
    tau_d *= leg.D / nq / 3.0;
    leg.T_r = std::min(gait.ramp_s, tau_d);
    leg.T = tau_d + leg.T_r;
    leg.t0 = t;
    // ODE tables.
    const int n = std::max(2, static_cast<int>(std::ceil(leg.T / 0.01)));
    leg.dt = leg.T / n;
    leg.phi0 = phase_count;
    auto rhs = [&](double tau, double sv, double* ds, double* dphi) {
      const double r = leg.Ramp(tau);
      *ds = leg.Speed(std::clamp(sv, 0.0, leg.D)) * r;
      *dphi = leg.Freq(std::clamp(sv, 0.0, leg.D), gait) * (0.6 + 0.4 * r);
    };
    double sv = 0.0, phv = leg.phi0;
    leg.s.resize(n + 1);
    leg.ph.resize(n + 1);
    for (int k = 0; k <= n; ++k) {
      leg.s[k] = sv;
      leg.ph[k] = phv;
      if (k == n) break;
      const double tau = k * leg.dt, h = leg.dt;
      double k1s, k1p, k2s, k2p, k3s, k3p, k4s, k4p;
      rhs(tau, sv, &k1s, &k1p);
      rhs(tau + 0.5 * h, sv + 0.5 * h * k1s, &k2s, &k2p);
      rhs(tau + 0.5 * h, sv + 0.5 * h * k2s, &k3s, &k3p);
      rhs(tau + h, sv + h * k3s, &k4s, &k4p);
      sv += h / 6.0 * (k1s + 2 * k2s + 2 * k3s + k4s);
      phv += h / 6.0 * (k1p + 2 * k2p + 2 * k3p + k4p);
    }
    // Make s(T) = D exactly (RK4 leaves ~1e-9 relative), then the rates.
    const double scale = leg.s[n] > 0.0 ? leg.D / leg.s[n] : 1.0;
    leg.sd.resize(n + 1);
    leg.sdd.resize(n + 1);
    leg.phd.resize(n + 1);
    leg.phdd.resize(n + 1);
    constexpr double kDs_m = 1e-4;  // step of the numerical dw/ds, df/ds
    for (int k = 0; k <= n; ++k) {
      leg.s[k] = std::min(leg.D, leg.s[k] * scale);
      const double tau = k * leg.dt, r = leg.Ramp(tau), rd = leg.RampRate(tau);
      const double sk = leg.s[k];
      const double sa = std::max(0.0, sk - kDs_m), sb = std::min(leg.D, sk + kDs_m);
      const double w = leg.Speed(sk) * scale;
      const double dw = (leg.Speed(sb) - leg.Speed(sa)) * scale / (sb - sa);
      const double f = leg.Freq(sk, gait);
      const double df = (leg.Freq(sb, gait) - leg.Freq(sa, gait)) / (sb - sa);
      leg.sd[k] = w * r;
      leg.sdd[k] = dw * leg.sd[k] * r + w * rd;
      leg.phd[k] = f * (0.6 + 0.4 * r);
      leg.phdd[k] = df * leg.sd[k] * (0.6 + 0.4 * r) + f * 0.4 * rd;
    }
    // Step events: integer crossings of phi.
    double s_prev = 0.0;
    for (int k = 0; k < n; ++k) {
      const double pa = leg.ph[k], pb = leg.ph[k + 1];
      for (double m = std::floor(pa) + 1.0; m <= pb; m += 1.0) {
        if (m <= leg.phi0) continue;
        double lo = k * leg.dt, hi = (k + 1) * leg.dt;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          (leg.Interp(leg.ph, leg.phd, leg.phdd, mid, nullptr) < m ? lo : hi) = mid;
        }
        const double ts = 0.5 * (lo + hi);
        double rate = 0.0;
        (void)leg.Interp(leg.ph, leg.phd, leg.phdd, ts, &rate);
        const double ss = leg.Interp(leg.s, leg.sd, leg.sdd, ts, nullptr);
        Eigen::Vector2d p2;
        double psi;
        leg.EvalPath(ss, &p2, &psi);
        StepEvent ev;
        ev.t_s = leg.t0 + ts;
        ev.length_m = ss - s_prev;
        ev.mode = leg.mode;
        ev.azimuth_rad = Wrap2Pi(psi);
        ev.left_foot = static_cast<long long>(m) % 2 != 0;
        ev.frequency_hz = rate;
        tr.steps_.push_back(ev);
        s_prev = ss;
      }
    }
    phase_count = static_cast<int>(std::floor(leg.ph[n]));
    // Vertex passing times.
    for (std::size_t j = 0; j < nv; ++j) {
      const double target = leg.vs[j];
      double ttv;
      if (j == 0) {
        ttv = 0.0;
      } else if (j + 1 == nv) {
        ttv = leg.T;
      } else {
        double lo = 0.0, hi = leg.T;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (leg.Interp(leg.s, leg.sd, leg.sdd, mid, nullptr) < target ? lo : hi) = mid;
        }
        ttv = 0.5 * (lo + hi);
      }
      if (j + 1 == nv || vertex_leg[i0 + j] < 0) {
        vertex_time[i0 + j] = leg.t0 + ttv;
        vertex_leg[i0 + j] = static_cast<int>(tr.legs_.size());
      }
    }
    Entry en;
    en.kind = Entry::kLeg;
    en.t0 = t;
    en.t1 = t + leg.T;
    en.leg = static_cast<int>(tr.legs_.size());
    tr.path_length_m_ += leg.D;
    t += leg.T;
    const double psi_end = leg.path.back().psi0 + leg.path.back().dpsi;
    const double facing_end = psi_end + ModeOffset(leg.mode);
    tr.legs_.push_back(std::move(leg));
    tr.entries_.push_back(en);
    // Pause, then pivot toward the next leg.
    const RouteVertex& at = v[i1];
    const bool gnss_here = v[i1 - 1].gnss;
    add_still(at.pause_s, at, facing_end, psi_end, gnss_here, v[i1 - 1].mode);
    if (i1 + 1 < v.size()) {
      const double facing_next = seg_psi[i1] + ModeOffset(v[i1].mode);
      const double dpsi = WrapPi(facing_next - facing_end);
      if (std::abs(dpsi) > 1e-9) {
        Entry pv;
        pv.kind = Entry::kPivot;
        const double dur = std::max(0.8, std::abs(dpsi) / DegToRad(gait.pivot_rate_deg_s));
        pv.t0 = t;
        pv.t1 = t + dur;
        pv.floor_h = floor_height(at.floor);
        pv.p_ref = Eigen::Vector3d(at.p_m.x(), at.p_m.y(), pv.floor_h + mount.waist_height_m);
        pv.psi_a = facing_end;
        pv.psi_b = facing_end + dpsi;
        pv.walk_azimuth = psi_end;
        pv.gnss = gnss_here;
        pv.mode = v[i1].mode;
        tr.entries_.push_back(pv);
        t += dur;
      }
    }
    facing_prev = facing_end;
    walk_prev = psi_end;
    i0 = i1;
  }
  add_still(std::max(route.end_still_s, 1e-3), v.back(), facing_prev, walk_prev,
            v[v.size() - 2].gnss, v[v.size() - 2].mode);
  tr.duration_s_ = t;

  // Checkpoints: the device's true position when the vertex is passed.
  int cp_count = 0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (!v[k].checkpoint) continue;
    double tc = vertex_time[k];
    if (k == 0) tc = tr.legs_.front().t0;
    const Pose p = tr.PoseAt(tc);
    Checkpoint c;
    c.t_s = tc;
    c.p_enu_m = p.p_enu_m;
    c.floor = v[k].floor;
    c.label = v[k].label.empty() ? "cp" + std::to_string(cp_count) : v[k].label;
    ++cp_count;
    tr.checkpoints_.push_back(c);
  }
  return tr;
}

}  // namespace magmap::sim
