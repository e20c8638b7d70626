// `magmap navigate` and `magmap evaluate`: pedestrian dead reckoning over a
// log, and the accuracy of a trajectory against ground truth.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/log_io.h"
#include "magmap/navcore/map_field_reference.h"
#include "magmap/navcore/map_matcher.h"
#include "magmap/navcore/navigator.h"
#include "magmap/navcore/step_interpolation.h"
#include "magmap/navcore/trajectory_io.h"
#include "magmap/store/site_database.h"
#include "nav_config.h"

namespace magmap::cli {
namespace {

struct NavigateArgs {
  std::string log_path, out_path, format = "csv", input_format, columns, device, config, model;
  bool no_compass = false, no_gnss = false, profile_gyro_bias = false, smooth = false, use_reference = false, json = false;
  double no_gnss_after_s = NAN;
  double start_lat = NAN, start_lon = NAN, start_azimuth = NAN;
  int start_floor = 0;
  std::string date;
  std::string site;
  std::int64_t map_version = -1;  // -1: the latest
  bool no_map_match = false;
  bool steps_only = false;  // positions as the filter holds them (a staircase between steps)
  int particles = MapMatcherOptions{}.particles;
  std::uint64_t seed = 1;
};

// The site map a navigation run uses, and where it came from.
struct SiteMapInput {
  std::string db_path;
  store::SiteInfo site;
  std::int64_t version = 0;
  SiteMap map;
  std::vector<store::FloorInfo> floors;
};

SiteMapInput LoadSiteMap(const std::string& db_path, std::int64_t requested_version) {
  store::OpenOptions oo;
  oo.read_only = true;
  const store::SiteDatabase db = store::SiteDatabase::Open(db_path, oo);
  SiteMapInput in;
  in.db_path = db_path;
  in.site = db.GetSite();
  in.floors = db.ListFloors();
  in.version = ResolveMapVersion(db, requested_version, "--site");
  if (requested_version >= 0) db.GetMap(requested_version);  // InputError naming the version when absent
  in.map = db.LoadMap(in.version);
  return in;
}

// Floor spacing of a multi-floor site: the median height difference of
// successive floors (the barometer's floor detector needs one figure).
double SiteFloorHeight(const std::vector<store::FloorInfo>& floors, double fallback_m) {
  std::vector<double> d;
  for (std::size_t i = 1; i < floors.size(); ++i)
    d.push_back(std::abs(floors[i].height_m - floors[i - 1].height_m));
  if (d.empty()) return fallback_m;
  std::sort(d.begin(), d.end());
  return d[d.size() / 2] > 0.5 ? d[d.size() / 2] : fallback_m;
}

nlohmann::json SummaryJson(const NavSummary& s, std::size_t points) {
  return {{"duration_s", s.duration_s},
          {"distance_m", s.distance_m},
          {"steps", s.steps},
          {"steps_backward", s.steps_backward},
          {"steps_left", s.steps_left},
          {"steps_right", s.steps_right},
          {"steps_revised", s.steps_revised},
          {"steps_stairs", s.steps_stairs},
          {"time_dr_s", s.time_dr_s},
          {"compass_fused", s.compass_fused},
          {"compass_rejected", s.compass_rejected},
          {"compass_recovered", s.compass_recovered},
          {"compass_rejected_share",
           s.compass_fused + s.compass_rejected + s.compass_recovered > 0
               ? static_cast<double>(s.compass_rejected) /
                     (s.compass_fused + s.compass_rejected + s.compass_recovered)
               : 0.0},
          {"gnss_fused", s.gnss_fused},
          {"gnss_rejected", s.gnss_rejected},
          {"gnss_jumps", s.gnss_jumps},
          {"gnss_azimuth_fused", s.gnss_azimuth_fused},
          {"zero_rate_updates", s.zero_rate_updates},
          {"floor_changes", s.floor_changes},
          {"final_gyro_bias_deg_s", s.final_gyro_bias_deg_s},
          {"final_step_scale", s.final_step_scale},
          {"final_compass_bias_deg", s.final_compass_bias_deg},
          {"compass_bias_prior_deg", s.compass_bias_prior_deg},
          {"declination_deg", s.declination_deg},
          {"start_source", s.start_source},
          {"smoothed", s.smoothed},
          {"points", points}};
}

void RunNavigate(const NavigateArgs& a) {
  RefuseOutputOverInput(a.out_path, {a.log_path, a.site, a.device, a.config, a.model, a.columns});
  const TrajectoryFormat out_format = ParseTrajectoryFormat(a.format, "--format");
  NavigatorOptions o;
  if (!a.config.empty()) ApplyNavConfig(a.config, &o);
  Eigen::Vector3d gyro_scale = Eigen::Vector3d::Ones();
  if (!a.device.empty()) ApplyDeviceProfile(a.device, &o, a.profile_gyro_bias, &gyro_scale);
  ReadOptions ro;
  if (!a.input_format.empty()) ro.format = ParseLogFormat(a.input_format, "--input-format");
  ro.column_map_path = a.columns;
  const GeomagneticModel model = LoadModel(a.model);
  // The site map: its origin is the trajectory's ENU origin, its deviation
  // corrects the compass, its field gates it (map_field_reference.h).
  std::optional<SiteMapInput> site;
  std::unique_ptr<MapFieldReference> map_reference;
  if (!a.site.empty()) {
    site = LoadSiteMap(a.site, a.map_version);
    o.origin_lat_deg = site->site.origin.lat_deg;
    o.origin_lon_deg = site->site.origin.lon_deg;
    o.origin_height_m = site->site.origin.height_m;
    o.floor_height_m = SiteFloorHeight(site->floors, o.floor_height_m);
    MapFieldReferenceOptions mo;
    // Maps without a deviation layer are relative to the WMM at the site's date.
    const Eigen::Vector3d wmm =
        model.Evaluate(site->site.origin.lat_deg, site->site.origin.lon_deg,
                       site->site.origin.height_m, DecimalYear(site->site.date))
            .FieldEnu_uT();
    mo.wmm_declination_rad = std::atan2(wmm.x(), wmm.y());
    // A one-floor map serves every floor only on a one-floor site: on a
    // multi-floor site the floors the map lacks fall back to the model.
    mo.single_floor_for_all = site->floors.size() <= 1;
    map_reference = std::make_unique<MapFieldReference>(site->map, mo);
    o.field_reference = map_reference.get();
    std::fprintf(stderr, "magmap: site '%s': map version %lld, %zu floor(s)\n",
                 site->site.name.c_str(), static_cast<long long>(site->version),
                 site->map.floors.size());
  }
  std::fprintf(stderr, "[1/3] reading %s\n", a.log_path.c_str());
  SensorLog log = ReadLog(a.log_path, ro);
  ApplyGyroScale(gyro_scale, &log);
  if (!log.problems.empty())
    std::fprintf(stderr, "  %zu problem(s) in the log (see 'magmap log info')\n", log.problems.size());
  o.model = &model;
  if (!a.date.empty()) o.decimal_year = DecimalYear(ParseIsoDate(a.date, "--date"));
  o.use_compass = !a.no_compass;
  o.use_gnss = !a.no_gnss;
  // NaN: not given (the default); a time given must be one.
  if (std::isinf(a.no_gnss_after_s) || a.no_gnss_after_s < 0.0)
    throw InputError("", 0, "--no-gnss-after", "must be a number of seconds, not negative");
  if (std::isfinite(a.no_gnss_after_s)) o.no_gnss_after_s = a.no_gnss_after_s;
  if (std::isinf(a.start_azimuth) || std::abs(a.start_azimuth) > 360.0)
    throw InputError("", 0, "--start-azimuth", "must be an azimuth within +-360 degrees");
  o.use_reference_points = a.use_reference;
  o.smooth = a.smooth;
  if (std::isfinite(a.start_lat) != std::isfinite(a.start_lon))
    throw InputError("", 0, "--start-lat", "give both --start-lat and --start-lon");
  if (std::isfinite(a.start_lat)) CheckLatLon(a.start_lat, a.start_lon);
  o.start_lat_deg = a.start_lat;
  o.start_lon_deg = a.start_lon;
  o.start_azimuth_deg = a.start_azimuth;
  o.start_floor = a.start_floor;
  std::fprintf(stderr, "[2/3] navigating %zu gyro / %zu acc / %zu mag samples\n",
               log.gyro_radps.size(), log.acc_mps2.size(), log.mag_uT.size());
  NavResult r = Navigate(log, o);
  // Map matching: the map's |F| and vertical field as a position measurement
  // over the dead-reckoned track (map_matcher.h).
  std::optional<MapMatchSummary> match;
  if (site && !a.no_map_match) {
    MapMatcherOptions mo;
    mo.particles = a.particles;
    mo.single_floor_for_all = site->floors.size() <= 1;
    mo.seed = a.seed;
    const std::string bad = mo.Validate();
    if (!bad.empty()) throw InputError("", 0, "--particles", bad);
    std::fprintf(stderr, "  map matching with %d particles\n", mo.particles);
    MapMatchResult mm = MatchToMap(log, r, site->map, o, mo);
    r.points = std::move(mm.points);
    match = mm.summary;
    std::fprintf(stderr,
                 "  %d of %d updates on the map, mean correction %.2f m, heading offset %.2f "
                 "deg, step scale %.3f\n",
                 match->updates_fused, match->updates, match->mean_correction_m,
                 match->final_heading_offset_deg, match->final_step_scale);
    if (match->fell_back) std::fprintf(stderr, "  map matching: %s\n", match->message.c_str());
  }
  // Where the map served: the share of compass windows it corrected.
  std::size_t map_used = 0, compass_windows = 0;
  for (const TrajectoryPoint& p : r.points) {
    if (p.compass == CompassDecision::kNone) continue;
    ++compass_windows;
    map_used += p.map_used ? 1 : 0;
  }
  const double map_share =
      compass_windows > 0 ? static_cast<double>(map_used) / compass_windows : 0.0;
  // Between two steps the walker moves on while the filter holds: spread
  // each step over its duration (step_interpolation.h).
  if (!a.steps_only) InterpolateBetweenSteps(&r.points, o.steps.max_interval_s);
  std::fprintf(stderr, "[3/3] writing %s\n", a.out_path.c_str());
  WriteTrajectory(r.points, out_format, a.out_path, log.start_unix_s);
  const NavSummary& s = r.summary;
  const int compass_total = s.compass_fused + s.compass_rejected + s.compass_recovered;
  std::fprintf(stderr,
               "navigate: %.1f m in %d steps over %.1f s; %.1f s in dead reckoning; compass "
               "rejected %.1f%% of %d windows; gyro bias %.3f deg/s, step scale %.3f\n",
               s.distance_m, s.steps, s.duration_s, s.time_dr_s,
               compass_total > 0 ? 100.0 * s.compass_rejected / compass_total : 0.0, compass_total,
               s.final_gyro_bias_deg_s, s.final_step_scale);
  if (site)
    std::fprintf(stderr, "navigate: the site map served %.1f%% of %zu compass windows\n",
                 100.0 * map_share, compass_windows);
  if (a.json) {
    nlohmann::json j = SummaryJson(s, r.points.size());
    if (site) {
      j["site"] = {{"db", site->db_path},
                   {"name", site->site.name},
                   {"map_version", site->version},
                   {"map_used_windows", map_used},
                   {"compass_windows", compass_windows},
                   {"map_used_share", map_share}};
    } else {
      j["site"] = nullptr;
    }
    if (match) {
      j["map_match"] = {{"particles", match->particles},
                        {"updates", match->updates},
                        {"updates_fused", match->updates_fused},
                        {"resamples", match->resamples},
                        {"mean_ess_fraction", match->mean_ess_fraction},
                        {"mean_on_map_fraction", match->mean_on_map_fraction},
                        {"magnitude_bias_uT", match->magnitude_bias_uT},
                        {"up_bias_uT", match->up_bias_uT},
                        {"final_heading_offset_deg", match->final_heading_offset_deg},
                        {"final_step_scale", match->final_step_scale},
                        {"mean_correction_m", match->mean_correction_m},
                        {"updates_gated", match->updates_gated},
                        // NaN (no update on the map) is written as null.
                        {"median_nis", JsonNumber(match->median_nis)},
                        {"fell_back", match->fell_back},
                        {"map_variance_scale", match->map_variance_scale},
                        {"message", match->message}};
    } else {
      j["map_match"] = nullptr;
    }
    PrintJson(j);
  }
}

struct EvaluateArgs {
  std::string traj, truth, truth_format;
  bool json = false;
};

Track TrackFromLog(const std::string& path, const ReadOptions& ro) {
  const SensorLog log = ReadLog(path, ro);
  Track t;
  t.path = path;
  for (const auto& r : log.reference) t.points.push_back(TrackPointFromReference(r));
  if (t.points.empty()) throw InputError(path, 0, "reference", "the log has no reference points");
  return t;
}

void RunEvaluate(const EvaluateArgs& a) {
  const Track est = ReadTrackCsv(a.traj);
  Track truth;
  ReadOptions ro;
  if (!a.truth_format.empty()) ro.format = ParseLogFormat(a.truth_format, "--truth-format");
  const LogFormat detected = ro.format == LogFormat::kAuto ? DetectLogFormat(a.truth) : ro.format;
  if (detected == LogFormat::kAuto || detected == LogFormat::kMagmapCsv) {
    // A plain trajectory CSV (simulator truth or a reference trajectory),
    // unless it is a magmap log with reference points.
    truth = detected == LogFormat::kMagmapCsv ? TrackFromLog(a.truth, ro) : ReadTrackCsv(a.truth);
  } else {
    truth = TrackFromLog(a.truth, ro);
  }
  const AccuracyReport r = EvaluateTrack(est, truth);
  if (a.json) {
    PrintJson({{"points", r.n},
               {"mean_m", r.mean_m},
               {"rms_m", r.rms_m},
               {"p50_m", r.p50_m},
               {"p75_m", r.p75_m},
               {"p95_m", r.p95_m},
               {"max_m", r.max_m},
               {"final_m", r.final_m},
               {"checkpoints", r.checkpoints},
               {"checkpoint_errors_m", r.checkpoint_errors_m},
               {"checkpoint_mean_m", r.checkpoint_mean_m},
               {"checkpoint_p75_m", r.checkpoint_p75_m},
               {"checkpoint_max_m", r.checkpoint_max_m},
               {"wrong_floors", r.wrong_floors},
               {"ipin_score_m", r.ipin_score_m},
               {"truth_distance_m", r.truth_distance_m},
               {"estimate_distance_m", r.estimate_distance_m},
               {"distance_error_pct", r.distance_error_pct},
               {"final_error_pct_of_distance", r.final_error_pct_of_distance},
               {"mean_error_pct_of_distance", r.mean_error_pct_of_distance},
               {"heading_points", r.heading_n},
               {"heading_rms_deg", r.heading_rms_deg}});
    return;
  }
  fmt::print("horizontal error over {} truth points:\n", r.n);
  fmt::print("  mean {:.2f} m, RMS {:.2f} m, p50 {:.2f} m, p75 {:.2f} m, p95 {:.2f} m, max {:.2f} m\n",
             r.mean_m, r.rms_m, r.p50_m, r.p75_m, r.p95_m, r.max_m);
  fmt::print("  final {:.2f} m ({:.2f} % of {:.1f} m travelled)\n", r.final_m,
             r.final_error_pct_of_distance, r.truth_distance_m);
  fmt::print("travelled distance: estimate {:.1f} m vs truth {:.1f} m ({:+.2f} %)\n",
             r.estimate_distance_m, r.truth_distance_m, r.distance_error_pct);
  if (r.checkpoints > 0)
    fmt::print("checkpoints: {} , mean {:.2f} m, p75 {:.2f} m, max {:.2f} m, wrong floors {}, IPIN score {:.2f} m\n",
               r.checkpoints, r.checkpoint_mean_m, r.checkpoint_p75_m, r.checkpoint_max_m,
               r.wrong_floors, r.ipin_score_m);
  if (r.heading_n > 0) fmt::print("heading RMS: {:.2f} deg over {} points\n", r.heading_rms_deg, r.heading_n);
}

}  // namespace

void AddNavigateCommand(CLI::App& app) {
  auto a = std::make_shared<NavigateArgs>();
  CLI::App* cmd = app.add_subcommand("navigate", "Pedestrian dead reckoning over a sensor log");
  cmd->add_option("LOG", a->log_path, "Sensor log (any format 'magmap log info' reads)")->required();
  cmd->add_option("--out", a->out_path, "Trajectory file to write")->required();
  cmd->add_option("--format", a->format, "Trajectory format: csv, geojson, gpx, kml")->capture_default_str();
  cmd->add_option("--input-format", a->input_format, "Log format (default: detected)");
  cmd->add_option("--columns", a->columns, "Column map (YAML) for --input-format columns");
  cmd->add_option("--device", a->device, "Device profile JSON from 'magmap calibrate'");
  cmd->add_flag("--profile-gyro-bias", a->profile_gyro_bias,
                "Start from the device profile's gyro bias (default: estimated in the run; a "
                "MEMS gyro's bias changes between power-ons)");
  cmd->add_option("--config", a->config, "Navigation config YAML (see docs/navigation.md)");
  cmd->add_option("--site", a->site,
                  "Site database: its map corrects the compass (deviation, expected field), "
                  "its origin is the trajectory's");
  cmd->add_option("--map-version", a->map_version, "Map version of --site (default: the latest)");
  cmd->add_flag("--no-map-match", a->no_map_match,
                "With --site, use the map for the compass only: no map matching (the map's "
                "field magnitude and vertical component as a position measurement, a particle "
                "filter over the dead-reckoned track)");
  cmd->add_option("--particles", a->particles, "Particles of the map matching")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Random seed of the map matching (same seed, same result)")
      ->capture_default_str();
  cmd->add_option("--model", a->model, "Geomagnetic model COF file (default: WMM2025)");
  cmd->add_option("--date", a->date, "Date for the geomagnetic model (default: the log's)");
  cmd->add_flag("--no-compass", a->no_compass, "Do not use the magnetometer");
  cmd->add_flag("--no-gnss", a->no_gnss, "Do not use GNSS (start position still needed)");
  cmd->add_option("--no-gnss-after", a->no_gnss_after_s, "Ignore GNSS after this many seconds");
  cmd->add_flag("--use-reference-points", a->use_reference,
                "Fuse the log's reference points after the first (normally ground truth)");
  cmd->add_flag("--smooth", a->smooth, "Rauch-Tung-Striebel smoothing (offline)");
  cmd->add_flag("--steps-only", a->steps_only,
                "Positions as the filter holds them: moved at the steps only (default: each step "
                "spread over its duration, which looks one step ahead)");
  cmd->add_option("--start-lat", a->start_lat, "Start latitude (when no GNSS or reference point)");
  cmd->add_option("--start-lon", a->start_lon, "Start longitude");
  cmd->add_option("--start-azimuth", a->start_azimuth, "Start walking azimuth, degrees from true north");
  cmd->add_option("--start-floor", a->start_floor, "Floor at the start")->capture_default_str();
  cmd->add_flag("--json", a->json, "Print the summary as one JSON object on stdout");
  cmd->callback([a] { RunNavigate(*a); });
}

void AddEvaluateCommand(CLI::App& app) {
  auto a = std::make_shared<EvaluateArgs>();
  CLI::App* cmd = app.add_subcommand("evaluate", "Accuracy of a trajectory against ground truth");
  cmd->add_option("TRAJ", a->traj, "Trajectory CSV from 'magmap navigate'")->required();
  cmd->add_option("TRUTH", a->truth,
                  "Truth: simulator truth trajectory CSV, a reference trajectory CSV, or a log "
                  "whose reference points (POSI, waypoints) are the truth")
      ->required();
  cmd->add_option("--truth-format", a->truth_format, "Log format of TRUTH (default: detected)");
  cmd->add_flag("--json", a->json, "Print one JSON object");
  cmd->callback([a] { RunEvaluate(*a); });
}

}  // namespace magmap::cli
