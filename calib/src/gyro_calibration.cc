// Gyro bias from still intervals and scale from full turns (model in
// gyro_calibration.h).
#include "magmap/calib/gyro_calibration.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Geometry>
#include <fmt/core.h>

#include "magmap/calib/compass_swing.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

// Per-axis standard deviation of samples [begin, end).
double MaxAxisStd(const std::vector<Vec3Sample>& s, std::size_t begin, std::size_t end) {
  const double n = static_cast<double>(end - begin);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  for (std::size_t i = begin; i < end; ++i) {
    sum += s[i].v;
    sum2 += s[i].v.cwiseProduct(s[i].v);
  }
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Vector3d var = (sum2 / n - mean.cwiseProduct(mean)).cwiseMax(0.0);
  return std::sqrt(var.maxCoeff());
}

// Index of the first sample with t >= t_s.
std::size_t LowerIndex(const std::vector<Vec3Sample>& s, double t_s) {
  return static_cast<std::size_t>(
      std::lower_bound(s.begin(), s.end(), t_s,
                       [](const Vec3Sample& a, double t) { return a.t_s < t; }) -
      s.begin());
}

Eigen::Vector3d MeanIn(const std::vector<Vec3Sample>& s, double t0, double t1, std::size_t* n) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (std::size_t i = LowerIndex(s, t0); i < s.size() && s[i].t_s <= t1; ++i) {
    sum += s[i].v;
    ++count;
  }
  if (n != nullptr) *n = count;
  return count > 0 ? Eigen::Vector3d(sum / static_cast<double>(count))
                   : Eigen::Vector3d::Constant(NAN);
}

}  // namespace

std::vector<StillInterval> DetectStillIntervals(const SensorLog& log,
                                                const StillDetectionOptions& options) {
  std::vector<StillInterval> out;
  const auto& gyro = log.gyro_radps;
  const auto& acc = log.acc_mps2;
  const auto& mag = CalibrationMagStream(log);
  if (gyro.size() < 3 || acc.size() < 3) return out;
  const double t_first = std::max(gyro.front().t_s, acc.front().t_s);
  const double t_last = std::min(gyro.back().t_s, acc.back().t_s);
  bool open = false;
  double begin = 0.0, end = 0.0;
  auto close = [&] {
    if (open && end - begin >= options.min_duration_s) {
      StillInterval iv;
      iv.t_begin_s = begin;
      iv.t_end_s = end;
      iv.gyro_mean_radps = MeanIn(gyro, begin, end, &iv.gyro_samples);
      iv.acc_mean_mps2 = MeanIn(acc, begin, end, nullptr);
      out.push_back(iv);
    }
    open = false;
  };
  for (double t = t_first, next = t; t + options.window_s <= t_last; t = next) {
    const double t1 = t + options.window_s;
    // The next window; across a gap in the gyro's samples, the window that
    // starts at the next sample (the empty windows between are not still
    // either): one step per window with samples, not per window of a
    // timestamp's jump (a typo of 1e9 s, a time of -1e300 had hung here).
    next = t1;
    const std::size_t g_next = LowerIndex(gyro, t1);
    const bool gap = g_next < gyro.size() && gyro[g_next].t_s > t1 + options.window_s;
    if (gap) next = gyro[g_next].t_s;
    if (!(next > t)) break;  // no progress (|t| beyond the window's resolution)
    const std::size_t g0 = LowerIndex(gyro, t), g1 = LowerIndex(gyro, t1);
    const std::size_t a0 = LowerIndex(acc, t), a1 = LowerIndex(acc, t1);
    // Three samples per window at least, or the spread means nothing.
    bool still = g1 >= g0 + 3 && a1 >= a0 + 3 &&
                 MaxAxisStd(gyro, g0, g1) <= options.max_gyro_std_radps &&
                 MaxAxisStd(acc, a0, a1) <= options.max_acc_std_mps2;
    if (still) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::size_t i = g0; i < g1; ++i) mean += gyro[i].v;
      still = (mean / static_cast<double>(g1 - g0)).norm() <= options.max_gyro_mean_radps;
    }
    if (still && !mag.empty()) {
      const std::size_t m0 = LowerIndex(mag, t), m1 = LowerIndex(mag, t1);
      still = m1 < m0 + 3 || MaxAxisStd(mag, m0, m1) <= options.max_mag_std_uT;
    }
    if (still) {
      if (!open) begin = t;
      open = true;
      end = t1;
    } else {
      close();
    }
    if (gap) close();  // the empty windows skipped are not still
  }
  close();
  return out;
}

GyroCalibrationSummary CalibrateGyro(const SensorLog& log, const GyroCalibrationOptions& options,
                                     const MagCalibration* mag) {
  GyroCalibrationSummary s;
  s.still = DetectStillIntervals(log, options.still);
  if (s.still.empty()) {
    s.message = fmt::format(
        "no still interval of {:.0f} s or more: put the device down, untouched, for 5 s at the "
        "start and at the end of the recording",
        options.still.min_duration_s);
    return s;
  }
  GyroCalibration& cal = s.calibration;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double n = 0.0;
  for (const auto& iv : s.still) {
    sum += static_cast<double>(iv.gyro_samples) * iv.gyro_mean_radps;
    n += static_cast<double>(iv.gyro_samples);
    s.still_time_s += iv.t_end_s - iv.t_begin_s;
  }
  cal.bias_radps = sum / n;
  for (const auto& iv : s.still)
    s.bias_spread_radps = std::max(s.bias_spread_radps, (iv.gyro_mean_radps - cal.bias_radps).norm());
  // Temperature, when the log has one (the barometer's sensor).
  double temp_sum = 0.0;
  int temp_n = 0;
  for (const auto& p : log.pressure) {
    if (!std::isfinite(p.temperature_C)) continue;
    for (const auto& iv : s.still) {
      if (p.t_s >= iv.t_begin_s && p.t_s <= iv.t_end_s) {
        temp_sum += p.temperature_C;
        ++temp_n;
        break;
      }
    }
  }
  if (temp_n > 0) cal.temperature_C = temp_sum / temp_n;
  s.ok = true;
  s.message = fmt::format("bias from {} still intervals ({:.1f} s)", s.still.size(),
                          s.still_time_s);

  // Turns between consecutive still intervals (model in the header).
  const auto& gyro = log.gyro_radps;
  const auto& mag_stream = CalibrationMagStream(log);
  std::vector<Eigen::Matrix3d> R_world_body(s.still.size(), Eigen::Matrix3d::Constant(NAN));
  if (mag != nullptr && !mag_stream.empty()) {
    for (std::size_t i = 0; i < s.still.size(); ++i) {
      const Eigen::Vector3d m = MeanIn(mag_stream, s.still[i].t_begin_s, s.still[i].t_end_s, nullptr);
      if (m.allFinite()) R_world_body[i] = TriadAttitude(s.still[i].acc_mean_mps2, mag->Correct(m));
    }
  }
  for (std::size_t i = 0; i + 1 < s.still.size(); ++i) {
    TurnSegment seg;
    seg.t_begin_s = s.still[i].t_end_s;
    seg.t_end_s = s.still[i + 1].t_begin_s;
    Eigen::Vector3d up = s.still[i].acc_mean_mps2.normalized();
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    double total_rotation_rad = 0.0;
    for (std::size_t k = LowerIndex(gyro, seg.t_begin_s) + 1;
         k < gyro.size() && gyro[k].t_s <= seg.t_end_s; ++k) {
      const double dt = gyro[k].t_s - gyro[k - 1].t_s;
      if (!(dt > 0.0)) continue;
      const Eigen::Vector3d omega = 0.5 * (gyro[k].v + gyro[k - 1].v) - cal.bias_radps;
      v += omega * dt;
      seg.vertical_angle_rad += omega.dot(up) * dt;
      total_rotation_rad += omega.norm() * dt;
      // A world-fixed vector seen from the turning body: d(up)/dt = -omega x up.
      up = (up - omega.cross(up) * dt).normalized();
    }
    if (!(total_rotation_rad > 0.0)) {
      s.turns.push_back(seg);
      continue;
    }
    seg.gyro_angle_rad = v.norm();
    if (seg.gyro_angle_rad > 0.0) seg.axis_body = v / seg.gyro_angle_rad;
    seg.axis_body.cwiseAbs().maxCoeff(&seg.axis);
    seg.fixed_axis = seg.gyro_angle_rad >= 0.98 * total_rotation_rad;
    seg.about_vertical = std::fabs(seg.vertical_angle_rad) >= 0.95 * total_rotation_rad;
    if (seg.fixed_axis && R_world_body[i].allFinite() && R_world_body[i + 1].allFinite()) {
      const Eigen::AngleAxisd change(R_world_body[i].transpose() * R_world_body[i + 1]);
      const double residual = change.angle() * change.axis().dot(seg.axis_body);
      const double turns = std::round((seg.gyro_angle_rad - residual) / (2.0 * kPi));
      seg.true_angle_rad = residual + 2.0 * kPi * turns;
    }
    s.turns.push_back(seg);
  }

  // Least squares for k: rows theta (a o a)^T k = theta_g.
  constexpr double kMinTurn_rad = 1.5 * kPi;
  constexpr double kMeasuredAxisWeight = 0.8;  // a_i^2: within ~25 deg of the axis
  std::array<bool, 3> measured = {false, false, false};
  std::array<double, 3> known = {NAN, NAN, NAN};  // known-turn path: k per axis
  if (options.known_turns != 0) {
    // Only the total is known: it is credited to the axis most turns were about.
    int axis_votes[3] = {0, 0, 0};
    double total = 0.0;
    for (auto& seg : s.turns) {
      if (!seg.about_vertical) continue;
      total += seg.vertical_angle_rad;
      seg.used = true;
      ++axis_votes[seg.axis];  // a is the vertical here
    }
    const int axis = static_cast<int>(std::max_element(axis_votes, axis_votes + 3) - axis_votes);
    if (axis_votes[axis] > 0) {
      known[axis] = total / (2.0 * kPi * options.known_turns);
      measured[axis] = true;
    }
  } else {
    Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (auto& seg : s.turns) {
      if (!std::isfinite(seg.true_angle_rad) || std::fabs(seg.true_angle_rad) < kMinTurn_rad)
        continue;
      seg.used = true;
      const Eigen::Vector3d w = seg.axis_body.cwiseProduct(seg.axis_body);
      for (int ax = 0; ax < 3; ++ax) measured[ax] = measured[ax] || w(ax) >= kMeasuredAxisWeight;
      const Eigen::Vector3d row = seg.true_angle_rad * w;
      N += row * row.transpose();
      b += row * seg.gyro_angle_rad;  // theta > 0: a points along the turn
    }
    // Unmeasured axes are held at 1: their share moves to the right side.
    for (int ax = 0; ax < 3; ++ax) {
      if (measured[ax]) continue;
      b -= N.col(ax);
      N.row(ax).setZero();
      N.col(ax).setZero();
      N(ax, ax) = 1.0;
      b(ax) = 1.0;
    }
    if (measured[0] || measured[1] || measured[2]) {
      const Eigen::Vector3d k = N.ldlt().solve(b);
      for (int ax = 0; ax < 3; ++ax) known[ax] = measured[ax] ? k(ax) : NAN;
    }
  }
  for (int ax = 0; ax < 3; ++ax) {
    if (!measured[ax] || !std::isfinite(known[ax])) continue;
    const double k = known[ax];
    if (std::fabs(k - 1.0) <= options.max_scale_error) {
      cal.scale(ax) = k;
      cal.scale_measured[ax] = true;
      s.scale_ok = true;
      s.message += fmt::format("; {} scale from turns: {:.4f}", "xyz"[ax], k);
    } else {
      s.message += fmt::format(
          "; the turns about {} give an implausible scale {:.3f} (wrong turn count?), not used",
          "xyz"[ax], k);
    }
  }
  return s;
}

}  // namespace magmap
