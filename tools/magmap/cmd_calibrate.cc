// `magmap calibrate`: device calibration from a sensor log (magnetometer
// hard/soft iron or the 2-D compass swing, gyro bias/scale, step model),
// the quality gates with what to do when one fails, and the device profile.
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "magmap/calib/device_calibration.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/log_io.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {
namespace {

struct CalibrateArgs {
  std::string log;
  std::string format = "auto";
  std::string columns;
  double lat_deg = NAN;
  double lon_deg = NAN;
  double height_m = 0.0;
  std::string date;
  std::string geomag_model;
  double distance_m = NAN;
  int turns = 0;
  std::string out;
  std::string site;
  std::string device_name;
  std::string model = "auto";
  bool two_d = false;
  bool align_gyro = false;
  bool json = false;
};

nlohmann::json ReportJson(const DeviceCalibrationResult& r, double expected_field_uT,
                          double expected_inclination_deg) {
  nlohmann::json j = nlohmann::json::parse(DeviceProfileToJson(r.profile));
  if (r.has_mag) {
    j["residual_rms_pct"] = JsonNumber(r.mag.residual_rms_pct);
    j["model_reduced"] = r.mag.model_reduced;
    j["model_reason"] = r.mag.model_reason;
    j["observability"] = {{"offset", r.mag.observability[0]},
                          {"diagonal", r.mag.observability[1]},
                          {"full", r.mag.observability[2]}};
    j["fitted_field_uT"] = JsonNumber(r.mag.fitted_field_uT);
    j["magnitude_spread_pct"] = {{"before", JsonNumber(r.mag.raw_magnitude_spread_pct)},
                                 {"after", JsonNumber(r.mag.calibrated_magnitude_spread_pct)}};
    j["magnitude_spread_block_pct"] = {
        {"block_samples", kSpreadBlockSamples},
        {"before", JsonNumber(r.mag.raw_magnitude_spread_block_pct)},
        {"after", JsonNumber(r.mag.calibrated_magnitude_spread_block_pct)}};
    j["magnitude_spread_split_pct"] = {{"noise", JsonNumber(r.mag.magnitude_noise_floor_pct)},
                                       {"slow", JsonNumber(r.mag.calibrated_spread_above_noise_pct)}};
    j["mag_samples"] = r.mag.samples;
    nlohmann::json missing = nlohmann::json::array();
    for (const auto& m : r.coverage.missing_sides)
      missing.push_back({{"side", m.side}, {"regions", m.regions}});
    j["coverage_regions"] = {{"visited", r.coverage.regions_visited},
                             {"total", r.coverage.regions_total},
                             {"missing_by_side", missing}};
  } else {
    j["hard_iron_uT"] = nullptr;
    j["soft_iron"] = nullptr;
    j["residual_rms_uT"] = nullptr;
    j["coverage_pct"] = nullptr;
  }
  j["expected_field_uT"] = JsonNumber(expected_field_uT);
  j["expected_inclination_deg"] = JsonNumber(expected_inclination_deg);
  j["gyro_still_intervals"] = r.gyro.still.size();
  j["gyro_still_time_s"] = r.gyro.still_time_s;
  j["gyro_message"] = r.gyro.message;
  if (!r.alignment.message.empty()) {
    const MagAlignmentSummary& al = r.alignment;
    j["alignment"] = {{"ok", al.ok},
                      {"message", al.message},
                      {"pairs", al.pairs},
                      {"angle_deg", JsonNumber(RadToDeg(al.angle_rad))},
                      {"std_deg", {JsonNumber(RadToDeg(al.std_rad.x())), JsonNumber(RadToDeg(al.std_rad.y())),
                                   JsonNumber(RadToDeg(al.std_rad.z()))}},
                      {"residual_rms_uT", JsonNumber(al.residual_rms_uT)},
                      {"residual_rms_unaligned_uT", JsonNumber(al.residual_rms_unaligned_uT)}};
  }
  if (r.has_swing) {
    j["swing_residual_rms_deg"] = RadToDeg(r.swing.residual_rms_rad);
    j["swing_max_deviation_deg"] = RadToDeg(r.swing.max_deviation_rad);
  }
  if (r.has_step) {
    j["step_source"] = r.step.source;
    j["steps"] = r.step.steps;
    j["step_mean_frequency_hz"] = JsonNumber(r.step.mean_frequency_hz);
  }
  return j;
}

void PrintReport(const CalibrateArgs& a, const DeviceCalibrationResult& r,
                 double expected_field_uT) {
  fmt::print("Calibration of {} ({})\n", r.profile.device.empty() ? "the device" : r.profile.device,
             a.log);
  fmt::print("  convention: mag_raw = S * mag_true + h, corrected mag = S^-1 (mag_raw - h)\n");
  if (r.has_mag) {
    const MagCalibration& c = r.mag.calibration;
    fmt::print("Magnetometer ({} samples): {} model{}\n", r.mag.samples, MagModelName(c.model),
               a.two_d ? " (2-D)" : "");
    if (!r.mag.model_reason.empty()) fmt::print("  {}\n", r.mag.model_reason);
    fmt::print("  hard iron h   [{:9.3f} {:9.3f} {:9.3f}] uT  (|h| {:.1f} uT)\n",
               c.hard_iron_uT.x(), c.hard_iron_uT.y(), c.hard_iron_uT.z(), c.hard_iron_uT.norm());
    for (int i = 0; i < 3; ++i) {
      fmt::print("  {} [{:9.5f} {:9.5f} {:9.5f}]\n", i == 0 ? "soft iron S" : "           ",
                 c.soft_iron(i, 0), c.soft_iron(i, 1), c.soft_iron(i, 2));
    }
    fmt::print("  field |F|     {:.2f} uT ({})", r.mag.field_uT,
               r.mag.field_given ? "WMM at the site" : "estimated; S normalised to det S = 1");
    if (std::isfinite(expected_field_uT))
      fmt::print(", fitted {:.2f} uT", r.mag.fitted_field_uT);
    fmt::print("\n  residual RMS  {:.3f} uT ({:.2f} % of the field)\n", r.mag.residual_rms_uT,
               r.mag.residual_rms_pct);
    fmt::print("  |mag| spread  {:.2f} % before, {:.2f} % after ({:.2f} % on means of {} samples)\n",
               r.mag.raw_magnitude_spread_pct, r.mag.calibrated_magnitude_spread_pct,
               r.mag.calibrated_magnitude_spread_block_pct, kSpreadBlockSamples);
    if (std::isfinite(r.mag.magnitude_noise_floor_pct)) {
      fmt::print("                of which sensor noise {:.2f} %, slow (orientation-dependent) "
                 "{:.2f} %\n",
                 r.mag.magnitude_noise_floor_pct, r.mag.calibrated_spread_above_noise_pct);
    }
    if (!a.two_d) {
      fmt::print("  coverage      {}/{} sphere regions ({:.0f} %)\n", r.coverage.regions_visited,
                 r.coverage.regions_total, r.coverage.coverage_pct);
    }
  }
  if (r.has_swing) {
    const CompassDeviation& d = r.swing.deviation;
    fmt::print("Compass swing: delta = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi\n");
    fmt::print("  A {:.2f}  B {:.2f}  C {:.2f}  D {:.2f}  E {:.2f} deg (A not observable: 0)\n",
               RadToDeg(d.a_rad), RadToDeg(d.b_rad), RadToDeg(d.c_rad), RadToDeg(d.d_rad),
               RadToDeg(d.e_rad));
    fmt::print("  residual {:.2f} deg RMS, max deviation {:.1f} deg\n",
               RadToDeg(r.swing.residual_rms_rad), RadToDeg(r.swing.max_deviation_rad));
  }
  if (!r.alignment.message.empty()) {
    fmt::print("Alignment to the gyro: {}\n", r.alignment.message);
    if (r.has_alignment) {
      const Eigen::Matrix3d& m = r.alignment.r_body_mag;
      for (int i = 0; i < 3; ++i) {
        fmt::print("  {} [{:9.6f} {:9.6f} {:9.6f}]\n", i == 0 ? "R_body_mag" : "          ",
                   m(i, 0), m(i, 1), m(i, 2));
      }
    }
  }
  fmt::print("Gyro: {}\n", r.gyro.message);
  if (r.gyro.ok) {
    const GyroCalibration& g = r.gyro.calibration;
    fmt::print("  bias [{:.5f} {:.5f} {:.5f}] rad/s", g.bias_radps.x(), g.bias_radps.y(),
               g.bias_radps.z());
    if (std::isfinite(g.temperature_C)) fmt::print(" at {:.1f} C", g.temperature_C);
    fmt::print("\n");
  }
  if (r.has_step) {
    fmt::print("Step model ({}, {} steps): L = {:.3f} + {:.3f} f m{}; Weinberg K = {:.3f}\n",
               r.step.source, r.step.steps, r.step.linear.a_m, r.step.linear.b_m_per_hz,
               r.step.slope_observed ? "" : " (slope scaled from the prior)",
               r.step.weinberg.weinberg_k);
  }
  fmt::print("Gates:\n");
  for (const Gate& g : r.gates) {
    fmt::print("  {} {}\n", g.passed ? "pass" : "FAIL", FormatGate(g));
    if (!g.passed) fmt::print("       what to do: {}\n", g.advice);
  }
  for (const auto& n : r.notes) fmt::print("Note: {}\n", n);
  fmt::print("Result: {}\n", r.passed ? "calibration passed" : "calibration FAILED");
}

// Stores the profile as the device of that name (the profile's device),
// replacing the profile of an existing device of the same name.
void WriteToSite(store::SiteDatabase& db, const DeviceProfile& p) {
  const std::string name = p.device.empty() ? "device" : p.device;
  for (const auto& d : db.ListDevices()) {
    if (d.name == name) {
      db.UpdateDeviceProfile(d.id, DeviceProfileToJson(p));
      std::fprintf(stderr, "magmap: updated the profile of device '%s' (id %lld) in %s\n",
                   name.c_str(), static_cast<long long>(d.id), db.path().c_str());
      return;
    }
  }
  const std::int64_t id = db.AddDevice({name, p.device, DeviceProfileToJson(p)});
  std::fprintf(stderr, "magmap: added device '%s' (id %lld) to %s\n", name.c_str(),
               static_cast<long long>(id), db.path().c_str());
}

void RunCalibrate(const CalibrateArgs& a) {
  RefuseOutputOverInput(a.out, {a.log, a.site, a.columns, a.geomag_model});
  DeviceCalibrationOptions options;
  if (a.model == "auto") {
    options.mag.auto_model = true;
    options.mag.model = MagModel::kFull;
  } else if (ParseMagModel(a.model, &options.mag.model)) {
    options.mag.auto_model = false;
  } else {
    throw InputError("", 0, "--model", "must be offset, diagonal, full or auto");
  }
  const bool has_lat = std::isfinite(a.lat_deg), has_lon = std::isfinite(a.lon_deg);
  if (has_lat != has_lon)
    throw InputError("", 0, has_lat ? "--lon" : "--lat", "give both --lat and --lon");
  if (std::isfinite(a.distance_m) && !(a.distance_m > 0.0))
    throw InputError("", 0, "--distance-m", "must be a positive distance in metres");
  if (a.align_gyro && a.two_d)
    throw InputError("", 0, "--align-gyro", "cannot be combined with --2d (flat turns do not "
                                            "determine the alignment)");

  // The site database is opened first so that a wrong path fails before
  // the work; without --lat/--lon its origin gives the WMM field.
  std::optional<store::SiteDatabase> site;
  double lat_deg = a.lat_deg, lon_deg = a.lon_deg, height_m = a.height_m;
  if (!a.site.empty()) {
    site.emplace(store::SiteDatabase::Open(a.site));
    if (!has_lat) {
      const store::SiteInfo info = site->GetSite();
      lat_deg = info.origin.lat_deg;
      lon_deg = info.origin.lon_deg;
      height_m = info.origin.height_m;
      std::fprintf(stderr, "magmap: field check at the origin of site '%s' (%.6f, %.6f)\n",
                   info.name.c_str(), lat_deg, lon_deg);
    }
  }

  ReadOptions ro;
  ro.format = ParseLogFormat(a.format, "--format");
  ro.column_map_path = a.columns;
  if (ro.format == LogFormat::kColumns && a.columns.empty())
    throw InputError("", 0, "--columns", "the columns format needs --columns MAP (a YAML file)");
  std::fprintf(stderr, "magmap: reading %s\n", a.log.c_str());
  const SensorLog log = ReadLog(a.log, ro);

  // The date: --date, else the log's own start, else today.
  CivilDate date;
  if (!a.date.empty()) {
    date = ParseIsoDate(a.date, "--date");
  } else if (std::isfinite(log.start_unix_s)) {
    date = CivilFromDays(static_cast<long>(std::floor(log.start_unix_s / 86400.0)));
  } else {
    date = TodayUtc();
  }
  double expected_field_uT = NAN, inclination_deg = NAN;
  if (std::isfinite(lat_deg)) {
    CheckLatLon(lat_deg, lon_deg);
    CheckHeight(a.height_m, "--height-m");
    const GeomagneticModel model = LoadModel(a.geomag_model);
    const double year = DecimalYear(date);
    WarnIfOutsideValidity(model, year);
    const GeomagElements e = model.Evaluate(lat_deg, lon_deg, height_m, year);
    expected_field_uT = e.total_nT * kUtPerNt;
    inclination_deg = e.inclination_deg;
  }
  options.mag.field_uT = expected_field_uT;
  options.inclination_deg = inclination_deg;
  options.two_d = a.two_d;
  options.align_gyro = a.align_gyro;
  options.step.distance_m = a.distance_m;
  options.gyro.known_turns = a.turns;
  options.device_name = a.device_name;
  options.date = FormatIsoDate(date);

  std::fprintf(stderr, "magmap: calibrating (%zu magnetometer, %zu gyro samples)\n",
               CalibrationMagStream(log).size(), log.gyro_radps.size());
  const DeviceCalibrationResult r = CalibrateDevice(log, options);

  if (a.json) {
    PrintJson(ReportJson(r, expected_field_uT, inclination_deg));
  } else {
    PrintReport(a, r, expected_field_uT);
  }
  if (!r.passed) {
    const Gate* first = nullptr;
    int failed = 0;
    for (const Gate& g : r.gates) {
      if (!g.passed) {
        if (first == nullptr) first = &g;
        ++failed;
      }
    }
    if (first == nullptr) throw RuntimeError("calibration failed: no quality gate could be evaluated");
    throw RuntimeError(fmt::format("calibration failed gate {}{}: {}{}", FormatGate(*first),
                                   failed > 1 ? fmt::format(" (and {} more)", failed - 1) : "",
                                   first->advice,
                                   a.out.empty() ? "" : "; the profile was not written"));
  }
  if (!a.out.empty()) {
    SaveDeviceProfile(r.profile, a.out);
    std::fprintf(stderr, "magmap: wrote the device profile %s\n", a.out.c_str());
  }
  if (site) WriteToSite(*site, r.profile);
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate a device from a log: magnetometer hard/soft iron (or the 2-D compass swing), "
      "gyro bias/scale, step model; quality gates say what passed and what to do");
  cmd->add_option("log", args->log, "Sensor log (any supported format)")->required();
  cmd->add_option("--format", args->format,
                  "Log format: auto, csv, ipin, ilc2020, nmea, gpx, columns")
      ->capture_default_str();
  cmd->add_option("--columns", args->columns, "Column map (YAML) for --format columns");
  cmd->add_option("--lat", args->lat_deg, "Site latitude, degrees north (WMM field check)");
  cmd->add_option("--lon", args->lon_deg, "Site longitude, degrees east");
  cmd->add_option("--height-m", args->height_m, "Site height above the ellipsoid, metres")
      ->capture_default_str();
  cmd->add_option("--date", args->date, "Date YYYY-MM-DD (default: the log's, else today)");
  cmd->add_option("--geomag-model", args->geomag_model,
                  "Geomagnetic model COF file (default: the shipped WMM2025)");
  cmd->add_option("--distance-m", args->distance_m,
                  "Length of the walk in the log, metres (step-length model)");
  cmd->add_option("--turns", args->turns,
                  "Known number of full turns, counter-clockwise from above positive (gyro "
                  "scale); default: use the compass");
  cmd->add_option("--model", args->model,
                  "Magnetometer model: auto (largest the data support), offset, diagonal, full")
      ->capture_default_str();
  cmd->add_flag("--2d", args->two_d,
                "Units turned about the vertical only: compass-swing deviation model");
  cmd->add_flag("--align-gyro", args->align_gyro,
                "Also align the magnetometer axes to the gyro's (the rotation the 3-D fit cannot "
                "see; needs turns about several axes)");
  cmd->add_option("--out", args->out, "Write the device profile (JSON) here when it passes");
  cmd->add_option("--site", args->site,
                  "Also store the profile in this site database (as the device of that name; "
                  "its origin gives the field check when --lat/--lon are not given)");
  cmd->add_option("--device-name", args->device_name, "Device name (default: the log's)");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->footer(
      "Exit code 1 when a quality gate fails; the message names the gate and what to do.");
  cmd->callback([args] { RunCalibrate(*args); });
}

}  // namespace magmap::cli
