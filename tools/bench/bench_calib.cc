// Benchmarks of the device calibration (calib/), section "Calibration":
// accuracy on simulated calibration dances (three devices and seeds), the
// magnitude spread on the real captures in ../shared/data, and speed.
//
// The simulated dances are the simulator's calibration-dance scenario
// (maps/calibration-dance.yaml, its own device and two more devices set
// here, three run seeds); the speed case uses a small generator of random
// orientations in this file.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/Geometry>

#include "bench_registry.h"
#include "magmap/calib/calibration_gates.h"
#include "magmap/calib/compass_swing.h"
#include "magmap/calib/gyro_calibration.h"
#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {
namespace {

struct Device {
  MagCalibration truth;
  unsigned seed;
};

// Three devices: a phone-like one with cross-coupling, a strong hard iron
// (Nexus 5 class), and an IMU with larger axis gains.
std::vector<Device> Devices() {
  std::vector<Device> d(3);
  d[0].truth.hard_iron_uT = Eigen::Vector3d(35.0, -22.0, 120.0);
  d[0].truth.soft_iron << 1.04, 0.03, -0.02, 0.03, 0.97, 0.015, -0.02, 0.015, 1.01;
  d[0].seed = 1;
  d[1].truth.hard_iron_uT = Eigen::Vector3d(58.6, -56.1, 409.8);
  d[1].truth.soft_iron << 0.99, -0.028, 0.024, -0.028, 1.03, -0.014, 0.024, -0.014, 0.98;
  d[1].seed = 2;
  d[2].truth.hard_iron_uT = Eigen::Vector3d(-12.0, 8.0, -30.0);
  d[2].truth.soft_iron << 1.12, 0.05, 0.0, 0.05, 0.92, -0.03, 0.0, -0.03, 1.05;
  d[2].seed = 3;
  return d;
}

Eigen::Vector3d FieldEnu_uT() {
  static const Eigen::Vector3d f =
      GeomagneticModel::LoadDefault().Evaluate(46.52, 6.57, 400.0, 2026.2).FieldEnu_uT();
  return f;
}

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  return q.normalized().toRotationMatrix();
}

std::vector<Eigen::Vector3d> Dance(const MagCalibration& truth, int n, double noise_uT,
                                   unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, noise_uT);
  std::vector<Eigen::Vector3d> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d r_body_enu = RandomRotation(rng);
    out.push_back(truth.Distort(r_body_enu * FieldEnu_uT()) +
                  Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  return out;
}

// RMS heading error (deg) of the calibrated compass for a device tilted up
// to 30 degrees in the undisturbed field, on noise-free samples so that the
// figure is the calibration's error alone. Gravity is taken as known.
double HeadingErrorRmsDeg(const MagCalibration& truth, const MagCalibration& fit,
                          const Eigen::Vector3d& field_enu_uT, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), tilt(-DegToRad(30.0), DegToRad(30.0));
  double ss = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d r_enu_body =
        (Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    const Eigen::Matrix3d r_body_enu = r_enu_body.transpose();
    const Eigen::Vector3d up_body = r_body_enu * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d fwd = Eigen::Vector3d::UnitX();
    const double ideal = TiltCompensatedHeading(r_body_enu * field_enu_uT, up_body, fwd);
    const double got =
        TiltCompensatedHeading(fit.Correct(truth.Distort(r_body_enu * field_enu_uT)), up_body, fwd);
    ss += std::pow(WrapPi(got - ideal), 2);
  }
  return RadToDeg(std::sqrt(ss / n));
}

std::vector<Measurement> BenchSimulatedDances(const BenchContext& ctx) {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  sim::Scenario sc = sim::LoadScenario(FindDataFile("calibration-dance.yaml"));
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  const sim::RouteSpec route = sc.routes.front();
  std::vector<Device> devices = Devices();
  // Device 0 is the scenario's own (h, S in the YAML).
  devices[0].truth.hard_iron_uT = sc.device.mag.bias;
  devices[0].truth.soft_iron = sc.device.mag.matrix;
  double worst_h = 0.0, worst_s = 0.0, worst_heading = 0.0, worst_gyro_scale = 0.0;
  int gyro_axes_measured = 3;
  for (const Device& d : devices) {
    sc.device.mag.bias = d.truth.hard_iron_uT;
    sc.device.mag.matrix = d.truth.soft_iron;
    const sim::RouteSimulation out =
        sim::SimulateScenarioRoute(sc, scene, route, d.seed, ctx.quick ? 60.0 : 0.0);
    MagCalibration truth;
    truth.hard_iron_uT = out.device.mag_hard_iron_uT + out.device.mag_bias0_uT;
    truth.soft_iron = out.device.mag_soft_iron;
    const Eigen::Vector3d field_enu_uT = out.field.front().field_enu_uT;
    std::vector<Eigen::Vector3d> mag;
    for (const auto& m : CalibrationMagStream(out.log)) mag.push_back(m.v);
    MagCalibrationOptions options;
    options.field_uT = field_enu_uT.norm();
    const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
    worst_h = std::max(worst_h, (s.calibration.hard_iron_uT - truth.hard_iron_uT).norm());
    worst_s = std::max(worst_s, 100.0 * (s.calibration.soft_iron - truth.soft_iron).norm() /
                                    truth.soft_iron.norm());
    worst_heading = std::max(
        worst_heading, HeadingErrorRmsDeg(truth, s.calibration, field_enu_uT, d.seed + 100));
    // The gyro scale from the dance's full turns (gyro_calibration.h),
    // against the diagonal of the simulated gyro matrix.
    const GyroCalibrationSummary g = CalibrateGyro(out.log, {}, &s.calibration);
    int measured = 0;
    for (int axis = 0; axis < 3; ++axis) {
      if (!g.calibration.scale_measured[axis]) continue;
      ++measured;
      worst_gyro_scale =
          std::max(worst_gyro_scale, 100.0 * std::fabs(g.calibration.scale(axis) -
                                                       out.device.gyro_matrix(axis, axis)));
    }
    gyro_axes_measured = std::min(gyro_axes_measured, measured);
  }
  return {{"hard iron error (worst of 3)", worst_h, "uT", "< 0.3 uT",
           [](double v) { return v < 0.3; }},
          {"S relative error, Frobenius (worst of 3)", worst_s, "%", "< 0.5 %",
           [](double v) { return v < 0.5; }},
          {"heading error, tilted <= 30 deg (worst of 3)", worst_heading, "deg RMS", "< 0.5 deg",
           [](double v) { return v < 0.5; }},
          {"gyro scale error from the full turns, worst axis (worst of 3)", worst_gyro_scale, "%",
           "", nullptr},
          {"gyro axes with a measured scale (fewest of 3)", static_cast<double>(gyro_axes_measured),
           "", "", nullptr}};
}

SensorLog RealLog(const std::string& rel, const std::string& map) {
  ReadOptions ro;
  ro.format = LogFormat::kColumns;
  ro.column_map_path = FindDataFile("columns/" + map);
  return ReadLog(SharedDataDir() + "/" + rel, ro);
}

std::vector<Eigen::Vector3d> Values(const std::vector<Vec3Sample>& s) {
  std::vector<Eigen::Vector3d> m;
  m.reserve(s.size());
  for (const auto& x : s) m.push_back(x.v);
  return m;
}

std::vector<Eigen::Vector3d> Corrected(const MagCalibration& c,
                                       const std::vector<Eigen::Vector3d>& raw) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(raw.size());
  for (const auto& m : raw) out.push_back(c.Correct(m));
  return out;
}

const char* kNexus5Calib = "real/tyrex_attitude/datasets/android/calib_mag_Nexus5_d3/magnetometer.txt";

// The issue's target, "field-magnitude spread after calibration < 1 % of
// the field", is judged on the per-sample figure as the issue states it.
// That figure cannot fall below the sensor's noise along the field (an exact
// calibration leaves |mag| = F + noise): on the Nexus 5 the noise alone is
// 1.49 % of the field (0.70 uT), so the target is out of reach for this
// phone. The split (SplitMagnitudeSpread) shows how much of the spread is
// noise and how much a calibration error; Android's own calibrated stream
// of the same capture is the comparison.
std::vector<Measurement> BenchNexus5(const BenchContext&) {
  const SensorLog log = RealLog(kNexus5Calib, "tyrex_attitude.yaml");
  const auto mag = Values(CalibrationMagStream(log));
  MagCalibrationOptions options;
  // WMM at the authors' site (45.187778 N, 5.726945 E, 200 m) in 2016 is
  // outside WMM2025's validity; the field is estimated instead.
  const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
  const MagnitudeSpreadSplit android = SplitMagnitudeSpread(Values(log.mag_uT));
  const Eigen::Vector3d android_bias(58.98, -56.18, 409.82);  // README: Android's final bias
  // Autocorrelation of the calibrated magnitude at short lags: white noise
  // smoothed over about two readings gives ~0.5 at lag 1 and ~0 from lag 3.
  // A calibration error or an axis timing skew follows the rotation, which
  // lasts tens of samples, and would keep the correlation up at lag 3.
  std::vector<double> r;
  for (const auto& m : mag) r.push_back(s.calibration.Correct(m).norm());
  const double r_mean = std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(r.size());
  double c0 = 0.0;
  for (double x : r) c0 += (x - r_mean) * (x - r_mean);
  auto autocorr = [&](std::size_t lag) {
    double ck = 0.0;
    for (std::size_t i = 0; i + lag < r.size(); ++i) ck += (r[i] - r_mean) * (r[i + lag] - r_mean);
    return ck / c0;
  };
  return {{"field magnitude spread before", s.raw_magnitude_spread_pct, "%", "", {}},
          {"spread after, per sample (the target's figure)", s.calibrated_magnitude_spread_pct,
           "%", "< 1 % (issue; unreachable: noise alone is ~1.5 %)",
           [](double v) { return v < 1.0; }},
          {"  of which sensor noise (fast part)", s.magnitude_noise_floor_pct, "%", "", {}},
          {"  of which slow part (calibration error, field gradient)",
           s.calibrated_spread_above_noise_pct, "%", "", {}},
          {"spread after, means of 10 samples", s.calibrated_magnitude_spread_block_pct, "%", "",
           {}},
          {"calibrated magnitude autocorrelation, lag 1 (20 ms)", autocorr(1), "", "", {}},
          {"calibrated magnitude autocorrelation, lag 3 (60 ms)", autocorr(3), "", "", {}},
          {"Android's calibrated stream, per sample", android.total_pct, "%", "", {}},
          {"Android's calibrated stream, slow part", android.slow_pct, "%", "", {}},
          {"distance to Android's bias", (s.calibration.hard_iron_uT - android_bias).norm(), "uT",
           "", {}}};
}

std::vector<Measurement> BenchPlanar(const BenchContext&) {
  const auto mag = Values(CalibrationMagStream(
      RealLog("real/nliaudat_magcal/mag_out_sample.txt", "nliaudat_magcal.yaml")));
  const MagCalibrationSummary s = CalibrateMagnetometer(mag);
  return {{"field magnitude spread before", s.raw_magnitude_spread_pct, "%", "", {}},
          {"field magnitude spread after", s.calibrated_magnitude_spread_pct, "%", "", {}},
          {"model chosen (0 offset, 1 diagonal, 2 full)",
           static_cast<double>(static_cast<int>(s.calibration.model)), "", "offset (coverage)",
           [](double v) { return v == 0.0; }}};
}

// The other real magnetometer recordings are not calibration captures: the
// device was walked or moved in a room, so the spread holds the building's
// field as well as the sensor's errors, and the orientation coverage gate
// refuses a fit (which is the right answer). Before: the stream as
// recorded; after: with a calibration that passes its gates (the Nexus 5
// walk uses the same phone's calibration capture, which the authors pair
// with it), else the recording's own fit, marked by the coverage figure.
std::vector<Measurement> BenchOtherCaptures(const BenchContext&) {
  std::vector<Measurement> out;
  // Nexus 5 texting walk with deliberate magnetic perturbations.
  {
    const MagCalibrationSummary cal =
        CalibrateMagnetometer(Values(CalibrationMagStream(RealLog(kNexus5Calib, "tyrex_attitude.yaml"))));
    const SensorLog log = RealLog(
        "real/tyrex_attitude/datasets/android/Guillaume_Nexus5_Dist_Texting/magnetometer.txt",
        "tyrex_attitude.yaml");
    const auto walk = Values(CalibrationMagStream(log));
    // Before: Android's calibrated stream (the raw |mag| is dominated by the
    // 417-uT hard iron, so its relative spread means nothing).
    out.push_back({"Nexus 5 texting walk (perturbed): before (Android's calibration)",
                   MagnitudeSpreadPct(Values(log.mag_uT)), "%", "", {}});
    out.push_back({"Nexus 5 texting walk: after (calibration capture's h, S)",
                   MagnitudeSpreadPct(Corrected(cal.calibration, walk)), "%", "", {}});
  }
  // x-io Fusion example: already roughly calibrated, desk motion.
  {
    const SensorLog log = RealLog("real/xio_fusion/sensor_data.csv", "xio_fusion.yaml");
    const auto mag = Values(CalibrationMagStream(log));
    const MagCalibrationSummary s = CalibrateMagnetometer(mag);
    std::vector<Eigen::Vector3d> corrected = Corrected(s.calibration, mag);
    const CoverageSummary cov = SphereCoverage(corrected, log.axes);
    out.push_back({"x-io Fusion: spread before", s.raw_magnitude_spread_pct, "%", "", {}});
    out.push_back({"x-io Fusion: after (own fit; gate refuses it)",
                   s.calibrated_magnitude_spread_pct, "%", "", {}});
    out.push_back({"x-io Fusion: orientation coverage", cov.coverage_pct, "%", "", {}});
  }
  // Kok & Solin iPad walks: iOS-calibrated stream, indoors.
  for (const char* walk : {"square", "eight", "library", "mall"}) {
    const SensorLog log = RealLog(std::string("real/kok_solin_1d_magslam/csv/") + walk + ".csv",
                                  "kok_solin_1d_magslam.yaml");
    out.push_back({std::string("iPad walk '") + walk + "' (iOS-calibrated): spread",
                   MagnitudeSpreadPct(Values(log.mag_uT)), "%", "", {}});
  }
  return out;
}

std::vector<Measurement> BenchSpeed(const BenchContext& ctx) {
  const int n = ctx.quick ? 5000 : 100000;
  const auto mag = Dance(Devices()[0].truth, n, 0.3, 7);
  MagCalibrationOptions options;
  options.field_uT = FieldEnu_uT().norm();
  MagCalibrationSummary s;
  const double t = TimeSeconds([&] { s = CalibrateMagnetometer(mag, options); });
  return {{ctx.quick ? "time for 5k samples" : "time for 100k samples", t, "s", "< 1 s",
           [](double v) { return v < 1.0; }},
          {"solver iterations", static_cast<double>(s.iterations), "", "", {}}};
}

MAGMAP_BENCH_CASE({"Calibration", "Simulated calibration dance, 3 devices",
                   "maps/calibration-dance.yaml (160 s, 100 Hz, 0.4 uT noise, drift) with its "
                   "own device and two more, seeds 1-3; full model, WMM field given; heading "
                   "error on noise-free tilted samples",
                   BenchSimulatedDances});
MAGMAP_BENCH_CASE({"Calibration", "Nexus 5 capture (tyrex_attitude)",
                   "1362 raw samples, field estimated; README reference bias; the spread split "
                   "into noise and slow part (SplitMagnitudeSpread)",
                   BenchNexus5});
MAGMAP_BENCH_CASE({"Calibration", "Other real magnetometer recordings",
                   "walks and desk motion, not calibration captures: spread before/after",
                   BenchOtherCaptures});
MAGMAP_BENCH_CASE({"Calibration", "Planar HMC5883L capture (nliaudat)",
                   "243 samples of mostly flat turns: a negative coverage case",
                   BenchPlanar});
MAGMAP_BENCH_CASE({"Calibration", "100k samples",
                   "full model with WMM field, Ceres DENSE_QR, one thread", BenchSpeed});

}  // namespace
}  // namespace magmap::bench
