// The simulated walker and sensors against the truth they were made from:
// the accelerometer integrated with the true attitude gives back the true
// motion, the gyro integrates to the true attitude, the magnetometer with the
// true calibration and attitude removed is the true field; gravity at rest,
// the step model, checkpoints, stairs and the barometer, GNSS outages and
// errors, and determinism.
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "magmap/navcore/frames.h"
#include "magmap/sim/sensors.h"
#include "magmap/sim/trajectory.h"

namespace magmap::sim {
namespace {

const GeodeticPoint kOrigin{46.5191, 6.5668, 400.0};

RouteVertex V(double e, double n, StepMode mode = StepMode::kForward, double speed = 1.3,
              double pause = 0.0, int floor = 0) {
  RouteVertex v;
  v.p_m = Eigen::Vector2d(e, n);
  v.mode = mode;
  v.speed_mps = speed;
  v.pause_s = pause;
  v.floor = floor;
  v.checkpoint = true;
  return v;
}

// A short walk with a smooth corner, a pause, backward and side steps.
RouteSpec TestRoute() {
  RouteSpec r;
  r.name = "test";
  r.start_still_s = 5.0;
  r.end_still_s = 3.0;
  r.vertices = {V(0, 0),
                V(20, 0),
                V(20, 15, StepMode::kForward, 1.3, 3.0),
                V(20, 25, StepMode::kBackward, 0.6),
                V(20, 22, StepMode::kLeft, 0.5),
                V(17, 22),
                V(5, 22)};
  return r;
}

GaitOptions NoSway() {
  GaitOptions g;
  g.sway_m = 0.0;
  g.sway_deg = 0.0;
  return g;
}

struct SimSetup {
  Trajectory trajectory;
  MagneticScene scene;
  LocalEnu enu;
  DeviceModel device;
};

SimSetup MakeSetup(const DeviceModel& device, const GaitOptions& gait = GaitOptions{},
                const RouteSpec& route = TestRoute()) {
  std::vector<Dipole> dipoles = {
      Dipole{Eigen::Vector3d(10, 2, 0.5), Eigen::Vector3d(20, -10, 60), 0.3},
      Dipole{Eigen::Vector3d(21, 10, 1.0), Eigen::Vector3d(-5, 30, -20), 0.3}};
  LineCurrent l;
  l.a_enu_m = Eigen::Vector3d(-5, 18, 2.8);
  l.b_enu_m = Eigen::Vector3d(30, 18, 2.8);
  l.current_A = 20.0;
  l.ac_amplitude_A = 5.0;
  return SimSetup{Trajectory::Build(route, {FloorLevel{0, 0.0, "g"}, FloorLevel{1, 3.5, "1"}}, gait,
                                 device.mount, 99),
               MagneticScene(UniformEarthField(Eigen::Vector3d(1.2, 22.0, -42.6)), dipoles, {l}),
               LocalEnu(kOrigin), device};
}

RouteSimulation RunSim(const SimSetup& s, std::uint64_t seed = 5, double duration = 0.0) {
  SimulationOptions o;
  o.run_seed = seed;
  o.device_seed = 77;
  o.duration_s = duration;
  return SimulateRoute(s.trajectory, s.scene, s.enu, s.device, o);
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

TEST(WalkerSensorsTest, AccelerometerIntegratesToTheTrueMotion) {
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist));
  const RouteSimulation sim = RunSim(s);
  ASSERT_EQ(sim.log.acc_mps2.size(), sim.truth.size());
  // Remove gravity, rotate to ENU with the true attitude, integrate twice
  // (trapezoid on velocity and position, 100 Hz) over the first 45 s
  // (standing, starting, a 90-degree corner, 40 m of walking).
  // Tolerance 5 mm: the trapezoid's error on 2 Hz gait oscillations is
  // about (omega dt)^2 / 12 of their few-cm amplitude (measured: < 1 mm);
  // a simulator whose accelerometer disagreed with its trajectory by even
  // 1e-3 m/s^2 would be off by 1 cm here.
  constexpr double kPosTol_m = 0.005;
  constexpr double kVelTol_mps = 0.01;
  const double dt = 0.01;
  Eigen::Vector3d p = sim.truth[0].pose.p_enu_m;
  Eigen::Vector3d v = s.trajectory.StateAt(0.0).vel_enu_mps;
  auto a_enu = [&](std::size_t k) {
    const Pose& pose = sim.truth[k].pose;
    return Eigen::Vector3d(pose.R_enu_body * sim.log.acc_mps2[k].v + GravityEnu(kOrigin, pose.p_enu_m));
  };
  const std::size_t n = 4500;
  ASSERT_GT(sim.truth.size(), n);
  double max_err = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const Eigen::Vector3d v_next = v + 0.5 * (a_enu(k) + a_enu(k + 1)) * dt;
    p += 0.5 * (v + v_next) * dt;
    v = v_next;
    max_err = std::max(max_err, (p - sim.truth[k + 1].pose.p_enu_m).norm());
  }
  EXPECT_LT(max_err, kPosTol_m);
  EXPECT_LT((v - s.trajectory.StateAt((n - 1) * dt).vel_enu_mps).norm(), kVelTol_mps);
  // It did walk: over 30 m from the start.
  EXPECT_GT((p - sim.truth[0].pose.p_enu_m).norm(), 30.0);
}

TEST(WalkerSensorsTest, HandheldAccelerometerIntegratesToo) {
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kHandheld));
  const RouteSimulation sim = RunSim(s, 5, 40.0);
  constexpr double kPosTol_m = 0.005;
  Eigen::Vector3d p = sim.truth[0].pose.p_enu_m, v = Eigen::Vector3d::Zero();
  v = s.trajectory.StateAt(0.0).vel_enu_mps;
  double max_err = 0.0;
  for (std::size_t k = 0; k + 1 < sim.truth.size(); ++k) {
    auto a = [&](std::size_t i) {
      return Eigen::Vector3d(sim.truth[i].pose.R_enu_body * sim.log.acc_mps2[i].v +
                             GravityEnu(kOrigin, sim.truth[i].pose.p_enu_m));
    };
    const Eigen::Vector3d v_next = v + 0.5 * (a(k) + a(k + 1)) * 0.01;
    p += 0.5 * (v + v_next) * 0.01;
    v = v_next;
    max_err = std::max(max_err, (p - sim.truth[k + 1].pose.p_enu_m).norm());
  }
  EXPECT_LT(max_err, kPosTol_m);
}

TEST(WalkerSensorsTest, GyroIntegratesToTheTrueAttitude) {
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist));
  const RouteSimulation sim = RunSim(s);
  // R_{k+1} = R_k Exp(mean(w_k, w_{k+1}) dt) over the whole route (about
  // 80 s: corner, pause, pivots, backward and side steps, hip swing).
  // Tolerance 0.05 deg: second-order integration of 100 Hz samples of
  // ~0.5 rad/s oscillations (coning error ~ (w dt)^2 per cycle; measured
  // about 0.01 deg).
  constexpr double kAttTol_rad = DegToRad(0.05);
  Eigen::Matrix3d R = sim.truth.front().pose.R_enu_body;
  double max_err = 0.0;
  for (std::size_t k = 0; k + 1 < sim.log.gyro_radps.size(); ++k) {
    const Eigen::Vector3d w = 0.5 * (sim.log.gyro_radps[k].v + sim.log.gyro_radps[k + 1].v);
    R = R * Exp(w * 0.01);
    max_err = std::max(max_err, AngleBetween(R, sim.truth[k + 1].pose.R_enu_body));
  }
  EXPECT_LT(max_err, kAttTol_rad);
  // The walk turned the device by more than 180 degrees overall.
  EXPECT_GT(AngleBetween(sim.truth.front().pose.R_enu_body, sim.truth.back().pose.R_enu_body),
            DegToRad(80.0));
}

TEST(WalkerSensorsTest, RotationRouteGyroIntegratesToTheTrueAttitude) {
  RouteSpec r;
  r.name = "dance";
  r.type = RouteType::kRotations;
  r.start_still_s = 2.0;
  r.end_still_s = 2.0;
  r.rotations = {{Eigen::Vector3d::UnitZ(), 2 * kPi, 4.0, 0.5},
                 {Eigen::Vector3d::UnitX(), kPi, 3.0, 0.0},
                 {Eigen::Vector3d(1, 1, 1).normalized(), -1.5 * kPi, 5.0, 1.0},
                 {Eigen::Vector3d::UnitY(), 2 * kPi, 4.0, 0.0}};
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kHandheld), GaitOptions{}, r);
  const RouteSimulation sim = RunSim(s);
  constexpr double kAttTol_rad = DegToRad(0.05);
  Eigen::Matrix3d R = sim.truth.front().pose.R_enu_body;
  for (std::size_t k = 0; k + 1 < sim.log.gyro_radps.size(); ++k)
    R = R * Exp(0.5 * (sim.log.gyro_radps[k].v + sim.log.gyro_radps[k + 1].v) * 0.01);
  EXPECT_LT(AngleBetween(R, sim.truth.back().pose.R_enu_body), kAttTol_rad);
}

TEST(WalkerSensorsTest, MagnetometerWithTrueCalibrationIsTheTrueField) {
  DeviceModel d = NoiseFreeDevice(MountType::kHandheld);
  d.mag.bias = Eigen::Vector3d(12.0, -25.0, 40.0);
  d.mag.matrix << 1.05, 0.03, -0.02, 0.03, 0.94, 0.01, -0.02, 0.01, 1.02;
  const SimSetup s = MakeSetup(d);
  const RouteSimulation sim = RunSim(s);
  ASSERT_EQ(sim.log.mag_uT.size(), sim.field.size());
  ASSERT_EQ(sim.log.mag_uT.size(), sim.truth.size());
  // The true calibration: mag_raw = S mag_true + h.
  EXPECT_LT((sim.device.mag_soft_iron - d.mag.matrix).norm(), 1e-15);
  EXPECT_LT((sim.device.mag_hard_iron_uT - d.mag.bias).norm(), 1e-15);
  const Eigen::Matrix3d S_inv = sim.device.mag_soft_iron.inverse();
  constexpr double kTol_uT = 1e-9;
  double max_err = 0.0, max_disturbance = 0.0;
  for (std::size_t k = 0; k < sim.log.mag_uT.size(); ++k) {
    const Eigen::Vector3d m_true = S_inv * (sim.log.mag_uT[k].v - sim.device.mag_hard_iron_uT);
    const Eigen::Vector3d f_enu = sim.truth[k].pose.R_enu_body * m_true;
    max_err = std::max(max_err, (f_enu - sim.field[k].field_enu_uT).norm());
    max_disturbance =
        std::max(max_disturbance, (sim.field[k].field_enu_uT - sim.field[k].earth_enu_uT).norm());
    // And the truth field is the scene's field at the true position.
    ASSERT_LT((sim.field[k].field_enu_uT -
               s.scene.FieldAt_uT(sim.truth[k].pose.p_enu_m, sim.field[k].t_s))
                  .norm(),
              1e-12);
  }
  EXPECT_LT(max_err, kTol_uT);
  EXPECT_GT(max_disturbance, 1.0);  // the walk passed the sources
}

TEST(WalkerSensorsTest, AtRestTheAccelerometerReadsGravityUpAndTheGyroTheEarthRate) {
  DeviceModel d = NoiseFreeDevice(MountType::kWaist);
  d.earth_rotation = true;
  const SimSetup s = MakeSetup(d, NoSway());
  const RouteSimulation sim = RunSim(s, 5, 4.0);  // standing for the first 5 s
  const double g = NormalGravity(kOrigin.lat_deg, kOrigin.height_m + 1.0);
  for (std::size_t k = 0; k < sim.log.acc_mps2.size(); k += 50) {
    const Eigen::Vector3d f = sim.log.acc_mps2[k].v;
    EXPECT_NEAR(f.z(), g, 1e-6);  // waist FLU, level: +g on z (up)
    EXPECT_NEAR(f.head<2>().norm(), 0.0, 1e-6);
    const Eigen::Vector3d w_expect =
        sim.truth[k].pose.R_enu_body.transpose() * EarthRateEnu(kOrigin.lat_deg);
    EXPECT_LT((sim.log.gyro_radps[k].v - w_expect).norm(), 1e-9);
  }
  EXPECT_NEAR(g, 9.806, 0.002);  // normal gravity at 46.5 deg N, 401 m
}

TEST(WalkerSensorsTest, StepsFollowTheFrequencyAndLengthModel) {
  const GaitOptions gait;
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist), gait);
  const std::vector<StepEvent>& steps = s.trajectory.steps();
  ASSERT_GT(steps.size(), 40u);
  int n_fwd = 0, n_back = 0, n_left = 0, checked = 0;
  double total = 0.0;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const StepEvent& e = steps[k];
    total += e.length_m;
    n_fwd += e.mode == StepMode::kForward;
    n_back += e.mode == StepMode::kBackward;
    n_left += e.mode == StepMode::kLeft;
    EXPECT_GE(e.frequency_hz, 0.6 * gait.freq_min_hz);  // 0.6: the first step of a leg
    EXPECT_LE(e.frequency_hz, gait.freq_max_hz * 1.15);  // + personal variation
    EXPECT_GT(e.length_m, 0.0);
    // Cruising forward steps: L = a + b f within the personal variation.
    if (k > 0 && e.mode == StepMode::kForward && steps[k - 1].mode == StepMode::kForward &&
        e.t_s - steps[k - 1].t_s < 0.8 && s.trajectory.PoseAt(e.t_s).speed_mps > 1.15 &&
        s.trajectory.PoseAt(steps[k - 1].t_s).speed_mps > 1.15) {
      const double model = gait.step_length_a_m + gait.step_length_b_m_s * e.frequency_hz;
      EXPECT_NEAR(e.length_m, model, 0.2 * model) << k;
      EXPECT_GE(e.frequency_hz, gait.freq_min_hz * 0.9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
  EXPECT_GT(n_fwd, 30);
  EXPECT_GT(n_back, 2);
  EXPECT_GT(n_left, 2);
  // Steps account for the path, minus at most one closing step per leg.
  EXPECT_LT(total, s.trajectory.path_length_m() + 1e-9);
  EXPECT_GT(total, s.trajectory.path_length_m() - 5 * 0.8);
  // Feet alternate.
  for (std::size_t k = 1; k < steps.size(); ++k)
    if (steps[k].mode == steps[k - 1].mode && steps[k].t_s - steps[k - 1].t_s < 1.0) {
      EXPECT_NE(steps[k].left_foot, steps[k - 1].left_foot) << k;
    }
}

TEST(WalkerSensorsTest, MotionIsSmoothAndPlausibleEverywhere) {
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist));
  double max_a = 0.0, max_w = 0.0, max_vert = 0.0;
  const double walk_start = 5.0;
  for (double t = 0.0; t < s.trajectory.duration_s(); t += 0.001) {
    const KinematicState k = s.trajectory.StateAt(t);
    ASSERT_TRUE(k.acc_enu_mps2.allFinite() && k.omega_body_radps.allFinite()) << t;
    max_a = std::max(max_a, k.acc_enu_mps2.norm());
    max_w = std::max(max_w, k.omega_body_radps.norm());
    if (t > walk_start + 3.0 && t < walk_start + 12.0)
      max_vert = std::max(max_vert, k.acc_enu_mps2.z());
  }
  EXPECT_LT(max_a, 12.0);   // walking: a few m/s^2, no spikes at joins
  EXPECT_LT(max_w, 4.0);    // rad/s: a 180-degree pivot peaks at 1.875 x 90 deg/s
  // Heel strikes: upward peaks of 2..6 m/s^2 while cruising.
  EXPECT_GT(max_vert, 2.0);
  EXPECT_LT(max_vert, 6.0);
}

TEST(WalkerSensorsTest, CheckpointsAreTheTruePositionsNearTheVertices) {
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist));
  const RouteSpec r = TestRoute();
  const std::vector<Checkpoint>& cps = s.trajectory.checkpoints();
  ASSERT_EQ(cps.size(), r.vertices.size());
  for (std::size_t k = 0; k < cps.size(); ++k) {
    // Corners are cut by < 0.5 m; the device is 0.12 m ahead of the waist.
    EXPECT_LT((cps[k].p_enu_m.head<2>() - r.vertices[k].p_m).norm(), 0.6) << k;
    EXPECT_LT((cps[k].p_enu_m - s.trajectory.PoseAt(cps[k].t_s).p_enu_m).norm(), 1e-12);
    if (k > 0) {
      EXPECT_GT(cps[k].t_s, cps[k - 1].t_s);
    }
  }
}

TEST(WalkerSensorsTest, StairsChangeTheFloorAndThePressure) {
  RouteSpec r;
  r.name = "stairs";
  r.start_still_s = 5.0;
  r.vertices = {V(0, 0), V(5, 0), V(12, 0, StepMode::kForward, 1.3, 0.0, 1), V(20, 0, StepMode::kForward, 1.3, 0.0, 1)};
  const SimSetup s = MakeSetup(NoiseFreeDevice(MountType::kWaist), NoSway(), r);
  const RouteSimulation sim = RunSim(s);
  EXPECT_EQ(sim.truth.front().pose.floor, 0);
  EXPECT_EQ(sim.truth.back().pose.floor, 1);
  const double dp = sim.log.pressure.front().pressure_hPa - sim.log.pressure.back().pressure_hPa;
  // 3.5 m up: dp = p (1 - (1 - k (h + 3.5))^n / (1 - k h)^n), ~0.41 hPa near 400 m.
  const double h0 = kOrigin.height_m + 1.0;
  const double expect = StandardPressure_hPa(h0) - StandardPressure_hPa(h0 + 3.5);
  EXPECT_NEAR(dp, expect, 1e-3);
  EXPECT_NEAR(expect, 0.41, 0.02);
}

TEST(WalkerSensorsTest, GnssHasOutagesIndoorsAndCorrelatedErrorsOutside) {
  RouteSpec r;
  r.name = "open";
  r.start_still_s = 5.0;
  r.vertices = {V(0, 0), V(400, 0), V(400, 300), V(0, 300), V(0, 0)};
  SimSetup s = MakeSetup(DefaultDevice(MountType::kWaist), GaitOptions{}, r);
  SimulationOptions o;
  o.run_seed = 3;
  o.device_seed = 4;
  o.building_outlines = {{Eigen::Vector2d(100, -20), Eigen::Vector2d(200, -20),
                          Eigen::Vector2d(200, 20), Eigen::Vector2d(100, 20)}};
  const RouteSimulation sim = SimulateRoute(s.trajectory, s.scene, s.enu, s.device, o);
  ASSERT_GT(sim.log.gnss.size(), 600u);
  double sum2 = 0.0, sum_acc = 0.0;
  int n = 0;
  double last_indoor_t = -1.0;
  for (double t = 0; t < sim.duration_s; t += 1.0)
    if (InsidePolygon(o.building_outlines[0], s.trajectory.PoseAt(t).p_enu_m.head<2>()))
      last_indoor_t = t;
  ASSERT_GT(last_indoor_t, 0.0);
  for (const GnssFix& f : sim.log.gnss) {
    const Pose truth = s.trajectory.PoseAt(f.t_s);
    EXPECT_FALSE(InsidePolygon(o.building_outlines[0], truth.p_enu_m.head<2>())) << f.t_s;
    // Reacquisition after the outage takes reacquire_s.
    if (f.t_s > last_indoor_t) {
      EXPECT_GE(f.t_s, last_indoor_t + s.device.gnss.reacquire_s);
    }
    const Eigen::Vector3d e = s.enu.ToEnu(f.lat_deg, f.lon_deg, f.height_m) - truth.p_enu_m;
    sum2 += e.head<2>().squaredNorm();
    sum_acc += f.h_accuracy_m;
    ++n;
  }
  // Per-axis sigma 2.5 m; with tau = 60 s a 20-minute run has ~20
  // independent samples per axis, so the estimate is good to about 25 %,
  // and multipath jumps add to it.
  const double sigma = std::sqrt(sum2 / (2.0 * n));
  EXPECT_GT(sigma, 0.6 * s.device.gnss.sigma_h_m);
  EXPECT_LT(sigma, 2.5 * s.device.gnss.sigma_h_m);
  EXPECT_NEAR(sum_acc / n, 1.51 * s.device.gnss.sigma_h_m, 0.5 * s.device.gnss.sigma_h_m);
}

TEST(WalkerSensorsTest, SameSeedSameSamplesOtherSeedOtherNoise) {
  const SimSetup s = MakeSetup(DefaultDevice(MountType::kHandheld));
  const RouteSimulation a = RunSim(s, 8, 20.0), b = RunSim(s, 8, 20.0), c = RunSim(s, 9, 20.0);
  ASSERT_EQ(a.log.acc_mps2.size(), b.log.acc_mps2.size());
  for (std::size_t k = 0; k < a.log.acc_mps2.size(); ++k) {
    ASSERT_EQ(a.log.acc_mps2[k].v, b.log.acc_mps2[k].v);
    ASSERT_EQ(a.log.mag_uT[k].v, b.log.mag_uT[k].v);
  }
  EXPECT_NE(a.log.acc_mps2[100].v, c.log.acc_mps2[100].v);
  // The device constants come from the device seed: same across run seeds.
  EXPECT_EQ(a.device.mag_hard_iron_uT, c.device.mag_hard_iron_uT);
  EXPECT_NE(a.device.gyro_bias0_radps, c.device.gyro_bias0_radps);  // turn-on bias per run
}

TEST(WalkerSensorsTest, NoiseHasTheConfiguredStatistics) {
  DeviceModel d = NoiseFreeDevice(MountType::kWaist);
  d.gyro.noise_std = 0.01;
  const SimSetup s = MakeSetup(d, NoSway());
  const RouteSimulation sim = RunSim(s, 4, 4.5);  // standing: true rate 0
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (const Vec3Sample& g : sim.log.gyro_radps)
    for (int i = 0; i < 3; ++i) sum += g.v(i), sum2 += g.v(i) * g.v(i), ++n;
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(sd, 0.01, 0.001);  // 1350 draws: 2 % standard error
  EXPECT_NEAR(mean, 0.0, 0.001);
}

}  // namespace
}  // namespace magmap::sim
