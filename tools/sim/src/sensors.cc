// Sensor error models and the simulation of one route (models in sensors.h).
#include "magmap/sim/sensors.h"

#include <algorithm>
#include <cmath>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/sim/random.h"

namespace magmap::sim {
namespace {

constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84E2 = 6.69437999014e-3;
constexpr double kEarthRate_radps = 7.292115e-5;

Eigen::Matrix3d DrawMatrix(const TriadModel& m, Rng& rng) {
  Eigen::Matrix3d scale = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mis = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) {
    scale(i, i) += rng.Normal(m.scale_std);
    for (int j = 0; j < 3; ++j)
      if (i != j) mis(i, j) = rng.Normal(m.misalignment_std_rad);
  }
  return m.matrix * scale * mis;
}

double Quantise(double x, double q) { return q > 0.0 ? q * std::round(x / q) : x; }

Eigen::Vector3d Finish(const Eigen::Vector3d& y, const TriadModel& m) {
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) out(i) = std::clamp(Quantise(y(i), m.quantum), -m.range, m.range);
  return out;
}

// One triad's running state: bias random walk and noise.
struct TriadState {
  TriadState(const TriadModel& model, const Eigen::Matrix3d& matrix, const Eigen::Vector3d& b0,
             std::uint64_t seed, const std::string& stream)
      : m(model), M(matrix), bias(b0), rng(seed, stream) {}
  Eigen::Vector3d Measure(const Eigen::Vector3d& x, double dt) {
    const Eigen::Vector3d y = M * x + bias + rng.Normal3(m.noise_std);
    if (m.bias_rw > 0.0) bias += rng.Normal3(m.bias_rw * std::sqrt(dt));
    return Finish(y, m);
  }
  const TriadModel& m;
  Eigen::Matrix3d M;
  Eigen::Vector3d bias;
  Rng rng;
};

std::size_t SampleCount(double rate_hz, double duration_s) {
  if (!(rate_hz > 0.0)) return 0;
  return static_cast<std::size_t>(std::floor(duration_s * rate_hz + 1e-9)) + 1;
}

}  // namespace

DeviceModel DefaultDevice(MountType mount) {
  DeviceModel d;
  d.mount = DefaultMount(mount);
  d.name = mount == MountType::kHandheld ? "magmap-sim phone" : "magmap-sim waist IMU";
  d.acc.noise_std = 0.02;
  d.acc.bias_std = 0.05;
  d.acc.bias_rw = 2e-4;
  d.acc.scale_std = 0.005;
  d.acc.misalignment_std_rad = DegToRad(0.2);
  d.acc.range = 16.0 * kStandardGravity_mps2;
  d.gyro.noise_std = 0.002;
  d.gyro.bias_std = 0.005;
  d.gyro.bias_rw = 1e-4;
  d.gyro.scale_std = 0.003;
  d.gyro.misalignment_std_rad = DegToRad(0.2);
  d.gyro.range = DegToRad(2000.0);
  d.mag.noise_std = 0.3;
  d.mag.bias_device_std = 15.0;
  d.mag.bias_rw = 0.005;
  d.mag.scale_std = 0.03;
  d.mag.misalignment_std_rad = 0.02;
  d.mag.range = 4900.0;
  d.mag.quantum = 0.15;
  return d;
}

DeviceModel NoiseFreeDevice(MountType mount) {
  DeviceModel d;
  d.mount = DefaultMount(mount);
  d.name = "magmap-sim ideal";
  d.earth_rotation = false;
  d.baro.noise_std_hPa = 0.0;
  d.baro.bias_std_hPa = 0.0;
  d.baro.drift_hPa_sqrt_h = 0.0;
  d.gnss.sigma_h_m = 0.0;
  d.gnss.sigma_v_m = 0.0;
  d.gnss.multipath_rate_per_h = 0.0;
  d.gnss.speed_noise_mps = 0.0;
  return d;
}

DeviceTruth DrawDevice(const DeviceModel& device, std::uint64_t device_seed,
                       std::uint64_t run_seed) {
  Rng dev(device_seed, "device/" + device.name);
  Rng run(run_seed, "turn-on/" + device.name);
  DeviceTruth t;
  t.acc_matrix = DrawMatrix(device.acc, dev);
  t.gyro_matrix = DrawMatrix(device.gyro, dev);
  t.mag_soft_iron = DrawMatrix(device.mag, dev);
  t.mag_hard_iron_uT = device.mag.bias + dev.Normal3(device.mag.bias_device_std);
  t.acc_bias0_mps2 = device.acc.bias + dev.Normal3(device.acc.bias_device_std) +
                     run.Normal3(device.acc.bias_std);
  t.gyro_bias0_radps = device.gyro.bias + dev.Normal3(device.gyro.bias_device_std) +
                       run.Normal3(device.gyro.bias_std);
  t.mag_bias0_uT = run.Normal3(device.mag.bias_std);
  t.baro_bias_hPa = device.baro.bias_hPa + run.Normal(device.baro.bias_std_hPa);
  return t;
}

double NormalGravity(double lat_deg, double height_m) {
  // Somigliana's closed formula with the WGS84 constants (NIMA TR8350.2,
  // Eq. 4-1) and the free-air gradient -3.086e-6 s^-2.
  const double s2 = std::pow(std::sin(DegToRad(lat_deg)), 2);
  const double g0 = 9.7803253359 * (1.0 + 0.00193185265241 * s2) / std::sqrt(1.0 - kWgs84E2 * s2);
  return g0 - 3.086e-6 * height_m;
}

Eigen::Vector3d GravityEnu(const GeodeticPoint& origin, const Eigen::Vector3d& p) {
  const double s2 = std::pow(std::sin(DegToRad(origin.lat_deg)), 2);
  const double w = std::sqrt(1.0 - kWgs84E2 * s2);
  const double r_n = kWgs84A_m / w + origin.height_m;                           // prime vertical
  const double r_m = kWgs84A_m * (1.0 - kWgs84E2) / (w * w * w) + origin.height_m;  // meridian
  const Eigen::Vector3d up = Eigen::Vector3d(p.x() / r_n, p.y() / r_m, 1.0).normalized();
  return -NormalGravity(origin.lat_deg, origin.height_m + p.z()) * up;
}

Eigen::Vector3d EarthRateEnu(double lat_deg) {
  const double phi = DegToRad(lat_deg);
  return kEarthRate_radps * Eigen::Vector3d(0.0, std::cos(phi), std::sin(phi));
}

double StandardPressure_hPa(double height_m) {
  return 1013.25 * std::pow(1.0 - 2.25577e-5 * height_m, 5.25588);
}

bool InsidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

RouteSimulation SimulateRoute(const Trajectory& trajectory, const MagneticScene& scene,
                              const LocalEnu& enu, const DeviceModel& device,
                              const SimulationOptions& options) {
  RouteSimulation out;
  const double duration = options.duration_s > 0.0
                              ? std::min(options.duration_s, trajectory.duration_s())
                              : trajectory.duration_s();
  out.duration_s = duration;
  const GeodeticPoint& origin = enu.origin();
  out.device = DrawDevice(device, options.device_seed, options.run_seed);
  out.gravity_mps2 = NormalGravity(origin.lat_deg, origin.height_m);
  out.earth_rate_enu_radps =
      device.earth_rotation ? EarthRateEnu(origin.lat_deg) : Eigen::Vector3d::Zero();
  const std::uint64_t seed = options.run_seed;

  SensorLog& log = out.log;
  log.format = "magmap-sim";
  log.device = device.name;
  log.axes = AxesOf(device.mount.type);
  log.start_unix_s = options.start_unix_s;
  log.mag_calibrated = false;

  for (const StepEvent& s : trajectory.steps())
    if (s.t_s <= duration) out.steps.push_back(s);
  for (const Checkpoint& c : trajectory.checkpoints()) {
    if (c.t_s > duration) continue;
    out.checkpoints.push_back(c);
    ReferencePoint r;
    r.t_s = c.t_s;
    const GeodeticPoint g = enu.ToGeodetic(c.p_enu_m);
    r.has_latlon = true;
    r.lat_deg = g.lat_deg;
    r.lon_deg = g.lon_deg;
    r.has_local = true;
    r.east_m = c.p_enu_m.x();
    r.north_m = c.p_enu_m.y();
    r.up_m = c.p_enu_m.z();
    r.floor = c.floor;
    r.has_floor = true;
    r.label = c.label;
    log.reference.push_back(r);
  }

  // Work estimate for progress: inertial/magnetic samples dominate.
  const std::size_t n_acc = SampleCount(device.acc_rate_hz, duration);
  const std::size_t n_gyro = SampleCount(device.gyro_rate_hz, duration);
  const std::size_t n_mag = SampleCount(device.mag_rate_hz, duration);
  const std::size_t total_work = n_acc + n_gyro + n_mag + 1;
  std::size_t work_done = 0;
  auto tick = [&](std::size_t k) {
    ++work_done;
    if (options.progress && (k % 20000) == 0)
      options.progress(static_cast<double>(work_done) / total_work);
  };

  TriadState acc(device.acc, out.device.acc_matrix, out.device.acc_bias0_mps2, seed, "acc");
  TriadState gyro(device.gyro, out.device.gyro_matrix, out.device.gyro_bias0_radps, seed, "gyro");
  TriadState mag(device.mag, out.device.mag_soft_iron,
                 out.device.mag_hard_iron_uT + out.device.mag_bias0_uT, seed, "mag");
  log.acc_mps2.reserve(n_acc);
  log.gyro_radps.reserve(n_gyro);
  log.mag_uT.reserve(n_mag);
  out.field.reserve(n_mag);
  out.truth.reserve(SampleCount(options.truth_rate_hz, duration));

  // Sensors sharing one rate share the kinematic evaluation.
  const bool gyro_with_acc = device.gyro_rate_hz == device.acc_rate_hz;
  const bool mag_with_acc = device.mag_rate_hz == device.acc_rate_hz;
  const bool truth_with_acc = options.truth_rate_hz == device.acc_rate_hz;
  auto acc_sample = [&](const KinematicState& k, double dt) {
    const Eigen::Vector3d f_enu = k.acc_enu_mps2 - GravityEnu(origin, k.pose.p_enu_m);
    log.acc_mps2.push_back({k.t_s, acc.Measure(k.pose.R_enu_body.transpose() * f_enu, dt)});
  };
  auto gyro_sample = [&](const KinematicState& k, double dt) {
    const Eigen::Vector3d w =
        k.omega_body_radps + k.pose.R_enu_body.transpose() * out.earth_rate_enu_radps;
    log.gyro_radps.push_back({k.t_s, gyro.Measure(w, dt)});
  };
  auto mag_sample = [&](double t, const Pose& pose, double dt) {
    const Eigen::Vector3d f = scene.FieldAt_uT(pose.p_enu_m, t);
    log.mag_uT.push_back({t, mag.Measure(pose.R_enu_body.transpose() * f, dt)});
    out.field.push_back({t, pose.p_enu_m, f, scene.earth().At_uT(pose.p_enu_m)});
  };
  auto truth_sample = [&](double t, const Pose& pose) {
    out.truth.push_back({t, pose, enu.ToGeodetic(pose.p_enu_m)});
  };

  if (n_acc > 0) {
    const double dt = 1.0 / device.acc_rate_hz;
    for (std::size_t k = 0; k < n_acc; ++k) {
      const double t = k / device.acc_rate_hz;
      const KinematicState ks = trajectory.StateAt(t);
      acc_sample(ks, dt);
      if (gyro_with_acc) {
        gyro_sample(ks, dt);
        tick(k);
      }
      if (mag_with_acc) {
        mag_sample(t, ks.pose, dt);
        tick(k);
      }
      if (truth_with_acc) truth_sample(t, ks.pose);
      tick(k);
    }
  }
  if (!gyro_with_acc && n_gyro > 0) {
    const double dt = 1.0 / device.gyro_rate_hz;
    for (std::size_t k = 0; k < n_gyro; ++k) {
      gyro_sample(trajectory.StateAt(k / device.gyro_rate_hz), dt);
      tick(k);
    }
  }
  if (!mag_with_acc && n_mag > 0) {
    const double dt = 1.0 / device.mag_rate_hz;
    for (std::size_t k = 0; k < n_mag; ++k) {
      const double t = k / device.mag_rate_hz;
      mag_sample(t, trajectory.PoseAt(t), dt);
      tick(k);
    }
  }
  if (!truth_with_acc && options.truth_rate_hz > 0.0) {
    const std::size_t n = SampleCount(options.truth_rate_hz, duration);
    for (std::size_t k = 0; k < n; ++k) {
      const double t = k / options.truth_rate_hz;
      truth_sample(t, trajectory.PoseAt(t));
    }
  }

  // Barometer.
  Rng baro_rng(seed, "baro");
  double baro_drift = 0.0;
  std::vector<std::pair<double, double>> baro_bias_track;  // (t, bias + drift)
  const std::size_t n_baro = SampleCount(device.pressure_rate_hz, duration);
  log.pressure.reserve(n_baro);
  for (std::size_t k = 0; k < n_baro; ++k) {
    const double dt = 1.0 / device.pressure_rate_hz;
    const double t = k / device.pressure_rate_hz;
    const Pose pose = trajectory.PoseAt(t);
    const double h = origin.height_m + pose.p_enu_m.z() +
                     0.5 * (pose.p_enu_m.x() * pose.p_enu_m.x() +
                            pose.p_enu_m.y() * pose.p_enu_m.y()) /
                         kWgs84A_m;  // tangent plane above the ellipsoid (< 1 mm error)
    const double bias = out.device.baro_bias_hPa + baro_drift;
    double p = StandardPressure_hPa(h) + bias + baro_rng.Normal(device.baro.noise_std_hPa);
    p = Quantise(p, device.baro.quantum_hPa);
    log.pressure.push_back({t, p, NAN});
    baro_bias_track.emplace_back(t, bias);
    baro_drift += baro_rng.Normal(device.baro.drift_hPa_sqrt_h * std::sqrt(dt / 3600.0));
  }

  // GNSS.
  std::vector<std::pair<double, Eigen::Vector3d>> gnss_error_track;
  if (device.has_gnss && device.gnss.rate_hz > 0.0) {
    const GnssModel& g = device.gnss;
    Rng rng(seed, "gnss");
    const double dt = 1.0 / g.rate_hz;
    const double phi = g.tau_s > 0.0 ? std::exp(-dt / g.tau_s) : 0.0;
    const double q = std::sqrt(1.0 - phi * phi);
    Eigen::Vector3d err(rng.Normal(g.sigma_h_m), rng.Normal(g.sigma_h_m), rng.Normal(g.sigma_v_m));
    double next_mp = g.multipath_rate_per_h > 0.0 ? rng.Exponential(3600.0 / g.multipath_rate_per_h)
                                                  : std::numeric_limits<double>::infinity();
    double mp_until = -1.0;
    Eigen::Vector2d mp = Eigen::Vector2d::Zero();
    bool in_outage = false;
    double usable_from = 0.0;
    const std::size_t n = SampleCount(g.rate_hz, duration);
    for (std::size_t k = 0; k < n; ++k) {
      const double t = k / g.rate_hz;
      const KinematicState ks = trajectory.StateAt(t);
      const Eigen::Vector2d p2 = ks.pose.p_enu_m.head<2>();
      bool indoors = !ks.pose.gnss_allowed;
      for (const auto& poly : options.building_outlines)
        if (!indoors && poly.size() >= 3 && InsidePolygon(poly, p2)) indoors = true;
      // Error processes advance every epoch.
      err.x() = phi * err.x() + q * rng.Normal(g.sigma_h_m);
      err.y() = phi * err.y() + q * rng.Normal(g.sigma_h_m);
      err.z() = phi * err.z() + q * rng.Normal(g.sigma_v_m);
      if (t >= next_mp) {
        mp = Eigen::Vector2d(rng.Normal(g.multipath_sigma_m), rng.Normal(g.multipath_sigma_m));
        mp_until = t + g.multipath_duration_s * rng.Uniform(0.5, 1.5);
        next_mp = t + rng.Exponential(3600.0 / g.multipath_rate_per_h);
      }
      const bool mp_on = t < mp_until;
      if (indoors) {
        in_outage = true;
        continue;
      }
      if (in_outage) {  // reacquisition: a new, uncorrelated solution
        in_outage = false;
        usable_from = t + g.reacquire_s;
        err = Eigen::Vector3d(rng.Normal(g.sigma_h_m), rng.Normal(g.sigma_h_m),
                              rng.Normal(g.sigma_v_m));
      }
      if (t < usable_from) continue;
      const Eigen::Vector3d e_total =
          err + (mp_on ? Eigen::Vector3d(mp.x(), mp.y(), 0.0) : Eigen::Vector3d::Zero());
      gnss_error_track.emplace_back(t, e_total);
      const GeodeticPoint geo = enu.ToGeodetic(ks.pose.p_enu_m + e_total);
      GnssFix fix;
      fix.t_s = t;
      fix.lat_deg = geo.lat_deg;
      fix.lon_deg = geo.lon_deg;
      fix.height_m = geo.height_m;
      double acc_report = 1.51 * g.sigma_h_m * (1.0 + 0.15 * rng.Normal());
      if (mp_on) acc_report *= 1.5;
      fix.h_accuracy_m = std::max(0.3 * 1.51 * g.sigma_h_m, acc_report);
      if (g.sigma_h_m == 0.0) fix.h_accuracy_m = 0.0;
      const double ve = ks.vel_enu_mps.x() + rng.Normal(g.speed_noise_mps);
      const double vn = ks.vel_enu_mps.y() + rng.Normal(g.speed_noise_mps);
      fix.speed_mps = std::hypot(ve, vn);
      fix.course_deg = fix.speed_mps >= 0.3 ? RadToDeg(Wrap2Pi(std::atan2(ve, vn))) : NAN;
      fix.satellites = std::max(4, g.satellites + static_cast<int>(std::lround(rng.Normal(1.0))));
      fix.hdop = std::max(0.5, 0.9 + 0.15 * rng.Normal()) * (mp_on ? 1.5 : 1.0);
      log.gnss.push_back(fix);
    }
  }

  // Bias track at bias_rate_hz: a replay of the triads' random streams
  // (same seeds, same draw order, so the same biases as the samples had)
  // read at the track times.
  if (options.bias_rate_hz > 0.0) {
    TriadState acc_r(device.acc, out.device.acc_matrix, out.device.acc_bias0_mps2, seed, "acc");
    TriadState gyro_r(device.gyro, out.device.gyro_matrix, out.device.gyro_bias0_radps, seed,
                      "gyro");
    TriadState mag_r(device.mag, out.device.mag_soft_iron,
                     out.device.mag_hard_iron_uT + out.device.mag_bias0_uT, seed, "mag");
    auto advance = [](TriadState& s, double dt) {  // one sample: noise draw then walk
      (void)s.rng.Normal3(s.m.noise_std);
      if (s.m.bias_rw > 0.0) s.bias += s.rng.Normal3(s.m.bias_rw * std::sqrt(dt));
    };
    const std::size_t n = SampleCount(options.bias_rate_hz, duration);
    std::size_t ia = 0, ig = 0, im = 0, ib = 0, ie = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double t = k / options.bias_rate_hz;
      auto catch_up = [&](TriadState& s, std::size_t& i, std::size_t count, double rate) {
        while (i < count && i / rate < t) advance(s, 1.0 / rate), ++i;
      };
      catch_up(acc_r, ia, n_acc, device.acc_rate_hz);
      catch_up(gyro_r, ig, n_gyro, device.gyro_rate_hz);
      catch_up(mag_r, im, n_mag, device.mag_rate_hz);
      BiasRow row;
      row.t_s = t;
      row.acc_bias_mps2 = acc_r.bias;
      row.gyro_bias_radps = gyro_r.bias;
      row.mag_bias_uT = mag_r.bias;
      while (ib + 1 < baro_bias_track.size() && baro_bias_track[ib + 1].first <= t) ++ib;
      row.baro_bias_hPa = baro_bias_track.empty() ? 0.0 : baro_bias_track[ib].second;
      while (ie + 1 < gnss_error_track.size() && gnss_error_track[ie + 1].first <= t) ++ie;
      if (!gnss_error_track.empty() && gnss_error_track[ie].first <= t)
        row.gnss_error_enu_m = gnss_error_track[ie].second;
      out.biases.push_back(row);
    }
  }
  if (options.progress) options.progress(1.0);
  return out;
}

}  // namespace magmap::sim
