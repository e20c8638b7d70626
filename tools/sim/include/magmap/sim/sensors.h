// The simulated device's sensors, and the simulation of one route: truth
// motion (trajectory.h) and truth field (magnetic_field.h) in, a SensorLog
// and the truth it was made from out. Values in, values out: no file I/O.
//
// Inertial and magnetic triads (acc m/s^2, gyro rad/s, mag uT), per sample k:
//     y_k = sat(quant(M x_k + b_k + n_k)),  b_{k+1} = b_k + sigma_rw sqrt(dt) w_k
// with M = (I + diag(s)) (I + N) the scale-factor and misalignment matrix
// (s ~ N(0, scale_std^2), N's off-diagonal ~ N(0, misalignment_std^2)) drawn
// once per device, b_0 the fixed bias plus the run's turn-on bias ~ N(0,
// bias_std^2), n_k white ~ N(0, noise_std^2) (Groves, Principles of GNSS,
// Inertial, and Multisensor Integrated Navigation Systems, 2nd ed., sect.
// 4.4.6, Eq. 4.61). The true inputs x_k:
//   accelerometer: the specific force f_body = R_enu_body^T (a_enu - g_enu),
//     g_enu = -gamma n_up(p): gamma the WGS84 normal gravity (Somigliana,
//     Moritz 1980 "Geodetic Reference System 1980", with the free-air term
//     -3.086e-6 h), n_up the local vertical at p in the origin's ENU frame
//     (n_up ~ normalize(E / R_N, N / R_M, 1), R_N, R_M the prime-vertical and
//     meridian radii). At rest the accelerometer reads +gamma up (9.806 m/s^2
//     at 46.5 deg N). Coriolis 2 Omega x v (< 3e-4 m/s^2 walking) is left out.
//   gyroscope: omega_body + R_enu_body^T omega_ie_enu, the earth rate
//     omega_ie = Omega (0, cos lat, sin lat), Omega = 7.292115e-5 rad/s
//     (10.9 deg/h vertical at 46.5 deg N), when earth_rotation is on.
//   magnetometer, with the device's soft iron S and hard iron h:
//     m_body = S R_enu_body^T F_enu(p, t) + h + b_rw + n
//     (calibration convention: mag_raw = S mag_true + h).
// Barometer: p_hPa = 1013.25 (1 - 2.25577e-5 H)^5.25588 (ICAO standard
// atmosphere, ISO 2533:1975, troposphere) at the device's height above the
// ellipsoid H (the site height is used as an ISA altitude: the geoid and the
// day's weather are one more offset, part of the bias) + bias + drift (a
// random walk, weather) + white noise.
// GNSS: fixes at rate_hz with a first-order Gauss-Markov error per axis,
//     e_{k+1} = phi e_k + sigma sqrt(1 - phi^2) w_k,  phi = exp(-dt / tau)
// (Groves sect. 9.4; position errors of single-frequency receivers are
// correlated over tens of seconds), plus multipath jumps arriving as a
// Poisson process (rate per hour), each an offset ~ N(0, sigma_mp^2) per
// horizontal axis held for ~ duration, and outages: inside a building
// outline, on route segments flagged gnss: false, and for `reacquire_s`
// after an outage, when the error restarts from its stationary distribution.
// The reported accuracy is the 68 % horizontal radius of the modelled error,
// 1.51 sigma_h, with 15 % noise, raised by half during a multipath jump (a
// receiver notices multipath only in part: honest receivers are optimistic).
// Speed and course come from the true velocity plus N(0, speed_noise^2) per
// axis (Doppler); course is NaN below 0.3 m/s.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/sim/magnetic_field.h"
#include "magmap/sim/trajectory.h"

namespace magmap::sim {

struct TriadModel {
  double noise_std = 0.0;  // per sample, sensor unit
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();  // fixed part
  double bias_std = 0.0;         // turn-on bias per run, per axis
  double bias_device_std = 0.0;  // drawn once per device (the magnetometer's hard iron)
  double bias_rw = 0.0;          // random walk, unit / sqrt(s)
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();  // fixed part (mag: soft iron S)
  double scale_std = 0.0;          // relative, drawn per device
  double misalignment_std_rad = 0.0;  // off-diagonal, drawn per device
  double range = std::numeric_limits<double>::infinity();  // saturation, |y_i| <= range
  double quantum = 0.0;          // output resolution; 0: none
};

struct BaroModel {
  double noise_std_hPa = 0.03;
  double bias_hPa = 0.0;
  double bias_std_hPa = 1.0;      // per run
  double drift_hPa_sqrt_h = 0.3;  // random walk, hPa / sqrt(hour)
  double quantum_hPa = 0.0;
};

struct GnssModel {
  double rate_hz = 1.0;
  double sigma_h_m = 2.5;  // per horizontal axis
  double sigma_v_m = 5.0;
  double tau_s = 60.0;
  double multipath_rate_per_h = 4.0;
  double multipath_sigma_m = 8.0;
  double multipath_duration_s = 15.0;
  double reacquire_s = 5.0;
  double speed_noise_mps = 0.1;
  int satellites = 10;
};

struct DeviceModel {
  std::string name = "magmap-sim";
  MountOptions mount;
  double acc_rate_hz = 100.0;
  double gyro_rate_hz = 100.0;
  double mag_rate_hz = 100.0;
  double pressure_rate_hz = 25.0;  // 0: no barometer
  bool has_gnss = true;
  bool earth_rotation = true;
  TriadModel acc, gyro, mag;
  BaroModel baro;
  GnssModel gnss;
};
// A typical MEMS device (phone-grade IMU and magnetometer, consumer GNSS).
DeviceModel DefaultDevice(MountType mount);
// Everything ideal: no noise, bias, scale, misalignment, iron, quantisation,
// earth rate or GNSS error (tests).
DeviceModel NoiseFreeDevice(MountType mount);

// The device's constants actually drawn for a run.
struct DeviceTruth {
  Eigen::Matrix3d acc_matrix = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d gyro_matrix = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mag_soft_iron = Eigen::Matrix3d::Identity();  // S
  Eigen::Vector3d acc_bias0_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias0_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d mag_hard_iron_uT = Eigen::Vector3d::Zero();   // h
  Eigen::Vector3d mag_bias0_uT = Eigen::Vector3d::Zero();       // drifting part at t = 0
  double baro_bias_hPa = 0.0;
};
// Device constants from device_seed (fixed per device), turn-on biases from
// run_seed (new each run).
DeviceTruth DrawDevice(const DeviceModel& device, std::uint64_t device_seed,
                       std::uint64_t run_seed);

// WGS84 normal gravity (m/s^2) at a latitude and ellipsoidal height.
double NormalGravity(double lat_deg, double height_m);
// Gravity vector g_enu (m/s^2, pointing down) at p in the origin's ENU frame.
Eigen::Vector3d GravityEnu(const GeodeticPoint& origin, const Eigen::Vector3d& p_enu_m);
// Earth rotation rate in the origin's ENU frame (rad/s).
Eigen::Vector3d EarthRateEnu(double lat_deg);
// ICAO standard atmosphere pressure (hPa) at a height (m).
double StandardPressure_hPa(double height_m);

struct TruthRow {
  double t_s = 0.0;
  Pose pose;
  GeodeticPoint geo;
};
struct FieldRow {
  double t_s = 0.0;
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d field_enu_uT = Eigen::Vector3d::Zero();
  Eigen::Vector3d earth_enu_uT = Eigen::Vector3d::Zero();
};
struct BiasRow {
  double t_s = 0.0;
  Eigen::Vector3d acc_bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d mag_bias_uT = Eigen::Vector3d::Zero();  // h + drifting part
  double baro_bias_hPa = 0.0;                              // bias + drift
  Eigen::Vector3d gnss_error_enu_m = Eigen::Vector3d::Zero();  // at the last fix
};

struct SimulationOptions {
  std::uint64_t run_seed = 1;
  std::uint64_t device_seed = 1;
  double duration_s = 0.0;      // 0: the whole route; else at most this long
  double truth_rate_hz = 100.0;
  double bias_rate_hz = 1.0;
  std::vector<std::vector<Eigen::Vector2d>> building_outlines;  // GNSS outages inside
  double start_unix_s = 0.0;
  // Called now and then with the fraction done (0..1).
  std::function<void(double)> progress;
};

struct RouteSimulation {
  SensorLog log;  // reference = the checkpoints (lat/lon, local ENU, floor)
  double duration_s = 0.0;
  std::vector<TruthRow> truth;
  std::vector<StepEvent> steps;
  std::vector<Checkpoint> checkpoints;
  std::vector<FieldRow> field;   // at the magnetometer's sample times
  std::vector<BiasRow> biases;
  DeviceTruth device;
  double gravity_mps2 = 0.0;     // at the origin
  Eigen::Vector3d earth_rate_enu_radps = Eigen::Vector3d::Zero();
};

// Simulates the device carried along `trajectory` through `scene`.
RouteSimulation SimulateRoute(const Trajectory& trajectory, const MagneticScene& scene,
                              const LocalEnu& enu, const DeviceModel& device,
                              const SimulationOptions& options);

// Point-in-polygon (even-odd rule).
bool InsidePolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);

}  // namespace magmap::sim
