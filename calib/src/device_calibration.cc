// The calibration run over a log (see device_calibration.h).
#include "magmap/calib/device_calibration.h"

#include <fmt/core.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

std::vector<Eigen::Vector3d> Values(const std::vector<Vec3Sample>& s) {
  std::vector<Eigen::Vector3d> v;
  v.reserve(s.size());
  for (const auto& x : s) v.push_back(x.v);
  return v;
}

Gate SwingGate(std::string name, double value, double limit, std::string unit, bool upper,
               std::string advice) {
  Gate g;
  g.name = std::move(name);
  g.value = value;
  g.limit = limit;
  g.unit = std::move(unit);
  g.upper = upper;
  g.passed = std::isfinite(value) && (upper ? value <= limit : value >= limit);
  if (!g.passed) g.advice = std::move(advice);
  return g;
}

// The 2-D hard iron (compass_swing.h) wrapped as an offset-model summary so
// the profile and the report treat both modes alike.
MagCalibrationSummary HorizontalHardIron(const SensorLog& log,
                                         const std::vector<Eigen::Vector3d>& mag,
                                         const DeviceCalibrationOptions& options) {
  MagCalibrationSummary s;
  s.samples = mag.size();
  s.requested_model = MagModel::kOffset;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& a : log.acc_mps2) up += a.v;
  const double f = options.mag.field_uT;
  const double field_up =
      std::isfinite(f) && std::isfinite(options.inclination_deg)
          ? -f * std::sin(DegToRad(options.inclination_deg))
          : NAN;
  double rms = NAN;
  if (!FitHorizontalHardIron(mag, up, field_up, &s.calibration.hard_iron_uT, &rms)) {
    s.message = "the horizontal field samples do not form a circle: turn the device through a "
                "full circle";
    return s;
  }
  s.calibration.model = MagModel::kOffset;
  s.field_given = std::isfinite(f);
  s.field_uT = f;
  s.residual_rms_uT = rms;
  s.raw_magnitude_spread_pct = MagnitudeSpreadPct(mag);
  s.model_reason = "2-D: horizontal hard iron from a circle fit; soft iron in the deviation model";
  s.ok = true;
  s.message = s.model_reason;
  return s;
}

}  // namespace

DeviceCalibrationResult CalibrateDevice(const SensorLog& log,
                                        const DeviceCalibrationOptions& options) {
  DeviceCalibrationResult r;
  DeviceProfile& p = r.profile;
  p.device = options.device_name.empty() ? log.device : options.device_name;
  p.date = options.date;
  p.axes = AxisConventionName(log.axes);
  p.source_log = log.source_path;

  const auto& mag_stream = CalibrationMagStream(log);
  const bool want_step = std::isfinite(options.step.distance_m);
  if (mag_stream.empty() && !want_step)
    throw RuntimeError("the log has no magnetometer samples: nothing to calibrate");
  if (!mag_stream.empty() && log.mag_raw_uT.empty() && log.mag_calibrated) {
    r.notes.push_back(
        "the log's magnetometer stream is already calibrated by the device; this calibrates "
        "what remains");
  }

  // Magnetometer: 3-D fit, or in 2-D the hard iron first (offset model; the
  // flat turn leaves its vertical part undetermined, harmless for a level
  // heading) and the compass swing on the remainder.
  if (!mag_stream.empty()) {
    const std::vector<Eigen::Vector3d> mag = Values(mag_stream);
    if (options.two_d) {
      r.mag = HorizontalHardIron(log, mag, options);
    } else {
      r.mag = CalibrateMagnetometer(mag, options.mag);
    }
    if (!r.mag.ok) throw RuntimeError("the magnetometer calibration failed: " + r.mag.message);
    r.has_mag = true;
    std::vector<Eigen::Vector3d> corrected;
    corrected.reserve(mag.size());
    for (const auto& m : mag) corrected.push_back(r.mag.calibration.Correct(m));
    r.coverage = SphereCoverage(corrected, log.axes);
    if (r.mag.model_reduced) r.notes.push_back(r.mag.model_reason);
    p.has_mag = true;
    p.mag = r.mag.calibration;
    p.field_uT = r.mag.field_uT;
    p.field_from_wmm = r.mag.field_given;
    p.residual_rms_uT = r.mag.residual_rms_uT;
    p.coverage_pct = r.coverage.coverage_pct;
    if (!options.two_d) {
      r.gates = EvaluateMagGates(r.mag, r.coverage, options.limits, options.mag.field_uT,
                                 options.inclination_deg, log.axes);
    }
  }

  // Gyro (its bias feeds the compass swing's reference heading).
  r.gyro = CalibrateGyro(log, options.gyro, r.has_mag ? &r.mag.calibration : nullptr);
  if (r.gyro.ok) {
    p.has_gyro = true;
    p.gyro = r.gyro.calibration;
  } else if (!log.gyro_radps.empty()) {
    r.notes.push_back("gyro bias not estimated: " + r.gyro.message);
  }

  // Magnetometer-to-gyro alignment: a second stage on the corrected field,
  // with the gyro corrected by its own calibration.
  if (options.align_gyro) {
    if (options.two_d) {
      r.notes.push_back(
          "no magnetometer-to-gyro alignment in 2-D mode: turns about one axis cannot determine "
          "it");
    } else if (r.has_mag) {
      std::vector<Vec3Sample> corrected;
      corrected.reserve(mag_stream.size());
      for (const auto& m : mag_stream) corrected.push_back({m.t_s, r.mag.calibration.Correct(m.v)});
      MagAlignmentOptions ao = options.align;
      ao.gyro_bias_radps = r.gyro.calibration.bias_radps;
      ao.gyro_scale = r.gyro.calibration.scale;
      r.alignment = AlignMagToGyro(corrected, log.gyro_radps, ao);
      if (log.gyro_radps.empty()) r.alignment.message = "the log has no gyro samples to align to";
      r.has_alignment = r.alignment.ok;
      const double std_deg = r.alignment.ok ? RadToDeg(r.alignment.std_rad.maxCoeff()) : NAN;
      r.gates.push_back(SwingGate(
          "alignment_uncertainty", std_deg, options.limits.alignment_std_deg, "deg", true,
          r.alignment.ok ? "the gyro does not determine the magnetometer's rotation well enough: "
                           "turn the device steadily about at least two different axes (roll "
                           "it, then turn it end over end), away from steel"
                         : r.alignment.message));
      // The pair residual of a consistent model is the magnetometer noise of
      // two samples, sqrt(2) x the fit's residual per component; far above
      // it the gyro does not predict the field's rotation (clocks offset,
      // an unknown gyro bias, a field that changed) and the rotation found
      // is not to be trusted whatever its sigma says.
      const double ratio = r.alignment.ok ? r.alignment.residual_rms_uT /
                                                (std::sqrt(2.0) * r.mag.residual_rms_uT)
                                          : NAN;
      r.gates.push_back(SwingGate(
          "alignment_consistency", ratio, options.limits.alignment_residual_ratio, "", true,
          r.alignment.ok
              ? fmt::format("the gyro does not predict how the field turned (pair residual {:.2f} "
                            "uT against {:.2f} uT of magnetometer noise): check that the gyro "
                            "and magnetometer share one clock, and rest the device for 5 s at "
                            "the start and the end so that the gyro bias is known",
                            r.alignment.residual_rms_uT,
                            std::sqrt(2.0) * r.mag.residual_rms_uT)
              : r.alignment.message));
      if (r.alignment.ok) {
        r.mag.calibration.r_body_mag = r.alignment.r_body_mag;
        r.mag.calibration.aligned = true;
        p.mag = r.mag.calibration;
      }
    }
  }

  if (options.two_d && r.has_mag) {
    CompassSwingOptions so;
    so.gyro_bias_radps = r.gyro.calibration.bias_radps;
    so.hard_iron_uT = r.mag.calibration.hard_iron_uT;
    r.swing = CalibrateCompassSwing(log, so);
    r.has_swing = r.swing.ok;
    if (r.swing.ok) {
      p.has_swing = true;
      p.swing = r.swing.deviation;
    }
    r.gates.push_back(SwingGate(
        "heading_coverage", r.swing.heading_coverage_pct, options.limits.swing_heading_coverage_pct,
        "%", false,
        fmt::format("the device turned through only {} of {} heading sectors: turn it slowly "
                    "through at least one full circle, level",
                    r.swing.sectors_visited, r.swing.sectors_total)));
    r.gates.push_back(SwingGate(
        "swing_residual_rms", RadToDeg(r.swing.residual_rms_rad),
        options.limits.swing_residual_rms_deg, "deg", true,
        r.swing.ok ? "the compass disagrees with the gyro beyond the deviation model: swing "
                     "away from steel and moving magnets, keep the device level and turn it "
                     "slowly"
                   : r.swing.message));
    Gate h = SwingGate("hard_iron_magnitude", r.mag.calibration.hard_iron_uT.norm(),
                       options.limits.hard_iron_max_uT, "uT", true,
                       "the offset is more than a device's own hard iron: remove magnets or "
                       "steel fixed to or near the device, or check the magnetometer unit");
    r.gates.push_back(h);
  }

  // Step model: with a known distance, or with GNSS in the log.
  if (want_step || !log.gnss.empty()) {
    r.step = CalibrateStepLength(log, options.step);
    if (r.step.ok) {
      r.has_step = true;
      p.has_step = true;
      p.step_linear = r.step.linear;
      p.step_slope_observed = r.step.slope_observed;
      p.weinberg_k = r.step.weinberg.weinberg_k;
    }
    if (want_step) {
      r.gates.push_back(SwingGate("steps_detected", static_cast<double>(r.step.steps), 10.0, "",
                                  false, r.step.message));
    } else if (!r.step.ok) {
      r.notes.push_back("step model not calibrated: " + r.step.message);
    }
  }

  if (!r.has_mag) r.notes.push_back("no magnetometer samples: magnetometer not calibrated");
  r.passed = AllGatesPassed(r.gates);
  p.gates = r.gates;
  p.passed = r.passed;
  p.notes = r.notes;
  return r;
}

}  // namespace magmap
