// `magmap survey import` stores a survey track in the site database;
// `magmap map solve` solves the site's magnetic map from the stored surveys
// and writes it as a new map version (mapper/map_solver.h).
//
// What an import records beside the log (in the survey's notes, one JSON
// object with "magmap_survey": 1): the magnetometer frame (body / world),
// the reference kind (trajectory / checkpoints / gnss), the mounting offset
// and the reference file. A --reference CSV (t_s plus east_m,north_m or
// lat_deg,lon_deg, optional floor) replaces the log's reference points:
// the simulator's truth_trajectory.csv is of this kind.
//
// The solve writes the map in one transaction (store/): a solve that fails
// (bad input, no convergence) writes nothing and the previous versions stay
// as they were. The map's statistics JSON is the solve report; its solver
// settings JSON the options used.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <sys/stat.h>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "cli_common.h"
#include "commands.h"
#include "solve_report.h"
#include "magmap/calib/device_profile.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {
namespace {

constexpr const char* kNotesKey = "magmap_survey";

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- --reference CSV ---------------------------------------------------------

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

// Reads t_s with east_m,north_m and/or lat_deg,lon_deg (optional up_m,
// floor). Other columns are ignored.
std::vector<ReferencePoint> ReadReferenceCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open the reference file");
  std::string line;
  if (!std::getline(in, line)) throw InputError(path, 1, "", "the reference file is empty");
  const std::vector<std::string> header = SplitCsv(line);
  const auto col = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const int ct = col("t_s"), ce = col("east_m"), cn = col("north_m"), cla = col("lat_deg"),
            clo = col("lon_deg"), cu = col("up_m"), cf = col("floor");
  if (ct < 0) throw InputError(path, 1, "t_s", "the reference CSV needs a t_s column");
  const bool local = ce >= 0 && cn >= 0, geo = cla >= 0 && clo >= 0;
  if (!local && !geo)
    throw InputError(path, 1, "east_m",
                     "the reference CSV needs east_m,north_m or lat_deg,lon_deg columns");
  std::vector<ReferencePoint> out;
  std::size_t line_no = 1;
  const auto number = [&](const std::vector<std::string>& f, int c) {
    if (c >= static_cast<int>(f.size()))
      throw InputError(path, line_no, header[static_cast<std::size_t>(c)], "missing value");
    const std::string& s = f[static_cast<std::size_t>(c)];
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
      throw InputError(path, line_no, header[static_cast<std::size_t>(c)],
                       "not a number: '" + s + "'");
    return v;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> f = SplitCsv(line);
    ReferencePoint r;
    r.t_s = number(f, ct);
    if (!out.empty() && r.t_s <= out.back().t_s)
      throw InputError(path, line_no, "t_s", "times must increase");
    if (local) {
      r.has_local = true;
      r.east_m = number(f, ce);
      r.north_m = number(f, cn);
      if (cu >= 0) r.up_m = number(f, cu);
    }
    if (geo) {
      r.has_latlon = true;
      r.lat_deg = number(f, cla);
      r.lon_deg = number(f, clo);
    }
    if (cf >= 0) {
      r.has_floor = true;
      r.floor = static_cast<int>(std::lround(number(f, cf)));
    }
    out.push_back(r);
  }
  if (out.size() < 2) throw InputError(path, line_no, "", "fewer than two reference points");
  return out;
}

// ---- Options: YAML config, JSON settings ------------------------------------

struct SolveConfig {
  MapSolverOptions solver;
  TrackOptions track;
  std::vector<std::size_t> current_lines;  // of solver.vertical_currents, in the file
  std::vector<std::size_t> column_lines;   // of solver.magnetic_columns, in the file
};

// A list option of places (vertical_currents, magnetic_columns): a YAML
// sequence of mappings whose keys are `keys` (floor an integer, the others
// metres), `required` among them; empty (~ or []): none. Calls `take` with
// each entry's values (the keys it gave, checked finite) and its line.
void ApplyPlaceList(const std::string& path, const std::string& key, const char* noun,
                    const YAML::Node& v, const std::vector<std::string>& keys, const std::vector<std::string>& required,
                    const std::function<void(const std::map<std::string, double>&, std::size_t)>& take) {
  const auto join = [](const std::vector<std::string>& words, const char* sep) {
    std::string out;
    for (const std::string& x : words) out += (out.empty() ? "" : sep) + x;
    return out;
  };
  const std::string all = join(keys, ", ");
  const std::string needs = join(required, " and ");
  if (!v.IsNull() && !v.IsSequence())
    throw InputError(path, static_cast<std::size_t>(v.Mark().line + 1), key,
                     "expected a list of {" + all + "}");
  std::size_t idx = 0;
  for (const YAML::Node& e : v) {
    const std::size_t at = static_cast<std::size_t>(e.Mark().line + 1);
    const std::string field = fmt::format("{}[{}]", key, idx++);
    if (!e.IsMap()) throw InputError(path, at, field, fmt::format("each {} needs {}", noun, needs));
    std::map<std::string, double> values;
    for (const auto& ek : e) {
      const std::string k = ek.first.as<std::string>("");
      const std::string sub = field + "." + k;
      if (std::find(keys.begin(), keys.end(), k) == keys.end())
        throw InputError(path, at, field, "unknown key '" + k + "' (" + all + ")");
      if (values.count(k) != 0) throw InputError(path, at, sub, "given twice");
      try {
        values[k] = k == "floor" ? static_cast<double>(ek.second.as<int>()) : ek.second.as<double>();
      } catch (const YAML::Exception&) {
        throw InputError(path, at, sub, k == "floor" ? "expected a floor index (integer)"
                                                     : "expected metres (a number)");
      }
      if (!std::isfinite(values[k])) throw InputError(path, at, sub, "must be finite");
    }
    for (const std::string& r : required)
      if (values.count(r) == 0)
        throw InputError(path, at, field, fmt::format("each {} needs {}", noun, needs));
    take(values, at);
  }
}

// Applies the keys of a flat YAML mapping; InputError (with the line) for
// an unknown key or a bad value.
void ApplyConfig(const std::string& path, SolveConfig* c) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, 0, "", "cannot open the config file");
  } catch (const YAML::Exception& e) {
    throw InputError(path, static_cast<std::size_t>(e.mark.line + 1), "", e.msg);
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw InputError(path, 1, "", "the config must be a mapping of options");
  MapSolverOptions& s = c->solver;
  TrackOptions& t = c->track;
  // Numbers of the solver (its rules: MapSolverOptions::Validate) and of the
  // track building (>= 0; the magnetometer noise > 0).
  std::map<std::string, double*> num = {
      {"curvature_roughness_uT_per_m", &s.curvature_roughness_uT_per_m},
      {"start_curvature_roughness_uT_per_m", &s.start_curvature_roughness_uT_per_m},
      {"gradient_roughness_uT", &s.gradient_roughness_uT},
      {"roughness_holdout_block_s", &s.roughness_holdout_block_s},
      {"roughness_factor_max", &s.roughness_factor_max},
      {"wmm_prior_sigma_uT", &s.wmm_prior_sigma_uT},
      {"wmm_prior_sigma_up_uT", &s.wmm_prior_sigma_up_uT},
      {"heading_sigma_factor_min", &s.heading_sigma_factor_min},
      {"heading_sigma_factor_max", &s.heading_sigma_factor_max},
      {"soft_iron_scale_sigma", &s.soft_iron_scale_sigma},
      {"soft_iron_axis_scale_sigma", &s.soft_iron_axis_scale_sigma},
      {"model_sigma_uT", &s.model_sigma_uT},
      {"current_radius_m", &s.current_radius_m},
      {"column_piece_m", &s.column_piece_m},
      {"column_moment_sigma_Am2", &s.column_moment_sigma_Am2},
      {"column_reach_m", &s.column_reach_m},
      {"column_core_m", &s.column_core_m},
      {"curl_sigma_uT", &s.curl_sigma_uT},
      {"position_gradient_uT_per_m", &s.position_gradient_uT_per_m},
      {"knot_interval_s", &s.knot_interval_s},
      {"gyro_bias_rw_radps_per_sqrt_s", &s.gyro_bias_rw_radps_per_sqrt_s},
      {"gyro_bias_sigma_radps", &s.gyro_bias_sigma_radps},
      {"mounting_offset_sigma_rad", &s.mounting_offset_sigma_rad},
      {"hard_iron_sigma_uT", &s.hard_iron_sigma_uT},
      {"known_hard_iron_sigma_uT", &s.known_hard_iron_sigma_uT},
      {"soft_iron_sigma", &s.soft_iron_sigma},
      {"loss_scale", &s.loss_scale},
      {"drop_outlier_scales", &s.drop_outlier_scales},
      {"episode_offset_sigma_uT", &s.episode_offset_sigma_uT},
      {"episode_min_s", &s.episode_min_s},
      {"function_tolerance", &s.function_tolerance},
      {"resolution_gain", &s.uncertainty.resolution_gain},
  };
  std::map<std::string, double*> track_num = {
      {"window_max_s", &t.window_max_s},
      {"window_max_move_m", &t.window_max_move_m},
      {"spike_threshold_uT", &t.spike_threshold_uT},
      {"mag_noise_uT", &t.mag_noise_uT},
      {"heading_window_s", &t.heading_window_s},
      {"heading_sigma_rad", &t.heading_sigma_rad},
      {"trajectory_sigma_m", &t.reference_options.trajectory_sigma_m},
      {"checkpoint_sigma_m", &t.reference_options.checkpoint_sigma_m},
      {"checkpoint_drift_frac", &t.reference_options.checkpoint_drift_frac},
  };
  std::map<std::string, int*> ints = {{"max_iterations", &s.max_iterations},
                                      {"start_iterations", &s.start_iterations},
                                      {"drop_outlier_iterations", &s.drop_outlier_iterations},
                                      {"num_threads", &s.num_threads},
                                      {"patch_radius", &s.uncertainty.patch_radius}};
  // The solver's own rules (MapSolverOptions::Validate) are judged once the
  // whole file is read, at the line of the option they name.
  std::map<std::string, std::size_t> key_line;
  for (const auto& kv : root) {
    // A key that is not a name (a list, a map) is an unknown option, not an escape.
    const std::string key = kv.first.as<std::string>("");
    const std::size_t line = static_cast<std::size_t>(kv.first.Mark().line + 1);
    const YAML::Node& v = kv.second;
    key_line[key] = line;
    try {
      if (num.count(key) != 0) {
        *num[key] = v.as<double>();
      } else if (track_num.count(key) != 0) {
        const double x = v.as<double>();
        if (key == "mag_noise_uT" && !(std::isfinite(x) && x > 0.0))
          throw InputError(path, line, key, "must be > 0");
        if (!std::isfinite(x) || x < 0.0) throw InputError(path, line, key, "must be >= 0");
        *track_num[key] = x;
      } else if (ints.count(key) != 0) {
        *ints[key] = v.as<int>();
      } else if (key == "estimate_mounting_offset") {
        s.estimate_mounting_offset = v.as<bool>();
      } else if (key == "estimate_heading_sigma") {
        s.estimate_heading_sigma = v.as<bool>();
      } else if (key == "field_first") {
        s.field_first = v.as<bool>();
      } else if (key == "select_roughness") {
        s.select_roughness = v.as<bool>();
      } else if (key == "episode_offsets") {
        s.episode_offsets = v.as<bool>();
      } else if (key == "loss") {
        if (!ParseRobustLoss(v.as<std::string>(), &s.loss))
          throw InputError(path, line, key, "expected none, huber or cauchy");
      } else if (key == "linear_solver") {
        if (!ParseLinearSolver(v.as<std::string>(), &s.linear_solver))
          throw InputError(path, line, key, "expected auto, sparse_cholesky, cgnr or tiled");
      } else if (key == "iron") {
        if (!ParseIronEstimation(v.as<std::string>(), &s.iron))
          throw InputError(path, line, key, "expected auto, none, hard or hard_soft");
      } else if (key == "cgnr_above_nodes") {
        s.cgnr_above_nodes = v.as<std::size_t>();
      } else if (key == "tile_above_nodes") {
        s.tile_above_nodes = v.as<std::size_t>();
      } else if (key == "vertical_currents") {
        // A list of {floor, east_m, north_m} (floor 0 when left out).
        s.vertical_currents.clear();
        c->current_lines.clear();
        ApplyPlaceList(path, key, "current", v, {"floor", "east_m", "north_m"}, {"east_m", "north_m"},
                       [&](const std::map<std::string, double>& e, std::size_t at) {
                         CurrentLocation loc;
                         if (e.count("floor") != 0) loc.floor_index = static_cast<int>(e.at("floor"));
                         loc.east_m = e.at("east_m");
                         loc.north_m = e.at("north_m");
                         s.vertical_currents.push_back(loc);
                         c->current_lines.push_back(at);
                       });
      } else if (key == "magnetic_columns") {
        // A list of {floor, east_m, north_m, bottom_m, top_m} (floor 0,
        // the heights ColumnLocation's, when left out).
        s.magnetic_columns.clear();
        c->column_lines.clear();
        ApplyPlaceList(
            path, key, "column", v, {"floor", "east_m", "north_m", "bottom_m", "top_m"},
            {"east_m", "north_m"}, [&](const std::map<std::string, double>& e, std::size_t at) {
              ColumnLocation col;
              if (e.count("floor") != 0) col.floor_index = static_cast<int>(e.at("floor"));
              col.east_m = e.at("east_m");
              col.north_m = e.at("north_m");
              if (e.count("bottom_m") != 0) col.bottom_m = e.at("bottom_m");
              if (e.count("top_m") != 0) col.top_m = e.at("top_m");
              if (!(col.top_m > col.bottom_m))
                throw InputError(path, at,
                                 fmt::format("{}[{}].top_m", key, s.magnetic_columns.size()),
                                 "must be above bottom_m");
              s.magnetic_columns.push_back(col);
              c->column_lines.push_back(at);
            });
      } else if (key == "tile_core_nodes" || key == "tile_overlap_nodes") {
        (key == "tile_core_nodes" ? s.tile_core_nodes : s.tile_overlap_nodes) = v.as<int>();
      } else {
        throw InputError(path, line, key, "unknown option");
      }
    } catch (const YAML::Exception&) {
      throw InputError(path, line, key, "bad value");
    }
  }
  if (MapSolverOptions::Problem bad = s.Validate(); !bad.empty()) {
    // The pair's rule broken by the minimum alone (the maximum the default).
    if (bad.field == "heading_sigma_factor_max" && key_line.count(bad.field) == 0)
      bad = {"heading_sigma_factor_min",
             fmt::format("must be <= heading_sigma_factor_max ({:g})", s.heading_sigma_factor_max)};
    const auto at = key_line.find(bad.field);
    throw InputError(path, at == key_line.end() ? 0 : at->second, bad.field, bad.message);
  }
}

nlohmann::json CurrentsJson(const std::vector<CurrentLocation>& currents) {
  nlohmann::json j = nlohmann::json::array();
  for (const CurrentLocation& c : currents)
    j.push_back({{"floor", c.floor_index}, {"east_m", c.east_m}, {"north_m", c.north_m}});
  return j;
}

nlohmann::json ColumnsJson(const std::vector<ColumnLocation>& columns) {
  nlohmann::json j = nlohmann::json::array();
  for (const ColumnLocation& c : columns)
    j.push_back({{"floor", c.floor_index},
                 {"east_m", c.east_m},
                 {"north_m", c.north_m},
                 {"bottom_m", c.bottom_m},
                 {"top_m", c.top_m}});
  return j;
}

nlohmann::json SettingsJson(const SolveConfig& c) {
  const MapSolverOptions& s = c.solver;
  const TrackOptions& t = c.track;
  return {{"curvature_roughness_uT_per_m", s.curvature_roughness_uT_per_m},
          {"start_curvature_roughness_uT_per_m", s.start_curvature_roughness_uT_per_m},
          {"gradient_roughness_uT", s.gradient_roughness_uT},
          {"select_roughness", s.select_roughness},
          {"roughness_holdout_block_s", s.roughness_holdout_block_s},
          {"roughness_factor_max", s.roughness_factor_max},
          {"wmm_prior_sigma_uT", s.wmm_prior_sigma_uT},
          {"wmm_prior_sigma_up_uT", s.wmm_prior_sigma_up_uT},
          {"model_sigma_uT", s.model_sigma_uT},
          {"current_radius_m", s.current_radius_m},
          {"curl_sigma_uT", s.curl_sigma_uT},
          {"vertical_currents", CurrentsJson(s.vertical_currents)},
          {"magnetic_columns", ColumnsJson(s.magnetic_columns)},
          {"column_piece_m", s.column_piece_m},
          {"column_moment_sigma_Am2", s.column_moment_sigma_Am2},
          {"column_reach_m", s.column_reach_m},
          {"column_core_m", s.column_core_m},
          {"position_gradient_uT_per_m", s.position_gradient_uT_per_m},
          {"knot_interval_s", s.knot_interval_s},
          {"gyro_bias_rw_radps_per_sqrt_s", s.gyro_bias_rw_radps_per_sqrt_s},
          {"gyro_bias_sigma_radps", s.gyro_bias_sigma_radps},
          {"estimate_mounting_offset", s.estimate_mounting_offset},
          {"estimate_heading_sigma", s.estimate_heading_sigma},
          {"heading_sigma_factor_min", s.heading_sigma_factor_min},
          {"heading_sigma_factor_max", s.heading_sigma_factor_max},
          {"soft_iron_scale_sigma", s.soft_iron_scale_sigma},
          {"soft_iron_axis_scale_sigma", s.soft_iron_axis_scale_sigma},
          {"field_first", s.field_first},
          {"iron", IronEstimationName(s.iron)},
          {"loss", RobustLossName(s.loss)},
          {"loss_scale", s.loss_scale},
          {"drop_outlier_scales", s.drop_outlier_scales},
          {"drop_outlier_iterations", s.drop_outlier_iterations},
          {"episode_offsets", s.episode_offsets},
          {"episode_min_s", s.episode_min_s},
          {"episode_offset_sigma_uT", s.episode_offset_sigma_uT},
          {"max_iterations", s.max_iterations},
          {"start_iterations", s.start_iterations},
          {"linear_solver", LinearSolverName(s.linear_solver)},
          {"patch_radius", s.uncertainty.patch_radius},
          {"resolution_gain", s.uncertainty.resolution_gain},
          {"window_max_s", t.window_max_s},
          {"window_max_move_m", t.window_max_move_m},
          {"spike_threshold_uT", t.spike_threshold_uT},
          {"heading_window_s", t.heading_window_s},
          {"heading_sigma_rad", t.heading_sigma_rad}};
}

// The site floors as the track options need them.
void SetFloorHeights(const std::vector<store::FloorInfo>& floors, TrackOptions* t) {
  t->floor_heights_m.clear();
  for (const store::FloorInfo& f : floors) t->floor_heights_m.emplace_back(f.index, f.height_m);
}

// Prepares one stored survey for the solve: the import settings from its
// notes, the device profile, the magnetometer stream that matches it.
SurveyTrack LoadTrack(const store::SiteDatabase& db, const store::SurveyRecord& rec,
                      const LocalEnu& enu, TrackOptions topt) {
  SensorLog log = db.LoadSurvey(rec.id);
  const nlohmann::json notes = nlohmann::json::parse(rec.notes, nullptr, false);
  if (notes.is_object() && notes.contains(kNotesKey)) {
    topt.frame = ParseMagFrame(notes.value("frame", "auto"), "frame");
    topt.reference = ParseReferenceKind(notes.value("reference", "auto"), "reference");
    topt.mounting_offset_rad = DegToRad(notes.value("mounting_offset_deg", 0.0));
  }
  if (rec.floor_index) {
    topt.has_floor = true;
    topt.floor = *rec.floor_index;
  }
  bool iron_known = log.mag_calibrated;
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  if (rec.device_id) {
    const store::DeviceRecord dev = db.GetDevice(*rec.device_id);
    const DeviceProfile p = DeviceProfileFromJson(dev.profile_json, "device '" + dev.name + "'");
    if (p.has_mag) {
      // The profile describes the raw magnetometer: use the raw stream when
      // the log has one; a log that holds only calibrated values needs none.
      if (!log.mag_raw_uT.empty()) {
        log.mag_uT.swap(log.mag_raw_uT);
        log.mag_calibrated = false;
      }
      if (!log.mag_calibrated) {
        S = p.mag.soft_iron;
        h = p.mag.hard_iron_uT;
        iron_known = true;
      }
    }
  }
  SurveyTrack t = BuildSurveyTrack(log, topt, &enu);
  t.id = rec.id;
  t.name = rec.name;
  t.soft_iron = S;
  t.hard_iron_uT = h;
  t.iron_known = iron_known;
  return t;
}

// ---- survey import -----------------------------------------------------------

struct ImportArgs {
  std::string db;
  std::string log;
  int floor = std::numeric_limits<int>::min();
  std::string device;
  std::string reference;
  std::string reference_kind = "auto";
  std::string format = "auto";
  std::string column_map;
  std::string frame = "auto";
  std::string name;
  double mounting_offset_deg = 0.0;
  bool json = false;
};

void RunImport(const ImportArgs& a) {
  store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const store::SiteInfo site = db.GetSite();
  const std::vector<store::FloorInfo> floors = db.ListFloors();
  if (a.floor != std::numeric_limits<int>::min()) db.GetFloor(a.floor);  // InputError if absent

  ReadOptions ro;
  ro.format = ParseLogFormat(a.format, "--format");
  ro.column_map_path = a.column_map;
  if (ro.format == LogFormat::kColumns && a.column_map.empty())
    throw InputError("", 0, "--column-map", "--format columns needs --column-map");
  SensorLog log = ReadLog(a.log, ro);
  ReferenceKind kind = ParseReferenceKind(a.reference_kind, "--reference-kind");
  if (!a.reference.empty()) {
    log.reference = ReadReferenceCsv(a.reference);
    if (kind == ReferenceKind::kAuto) kind = ReferenceKind::kTrajectory;
  }
  if (kind == ReferenceKind::kAuto) kind = DetectReferenceKind(log);
  const MagFrame frame_opt = ParseMagFrame(a.frame, "--frame");

  // Check now that the survey can be used (a reference, the sensors the
  // frame needs), so a bad import is refused rather than failing a solve.
  const LocalEnu enu(site.origin);
  TrackOptions topt;
  topt.frame = frame_opt;
  topt.reference = kind;
  if (!(std::isfinite(a.mounting_offset_deg) && std::abs(a.mounting_offset_deg) <= 360.0))
    throw InputError("", 0, "--mounting-offset-deg", "must be a number of degrees within +-360");
  topt.mounting_offset_rad = DegToRad(a.mounting_offset_deg);
  SetFloorHeights(floors, &topt);
  if (a.floor != std::numeric_limits<int>::min()) {
    topt.has_floor = true;
    topt.floor = a.floor;
  }
  // Only the site's floors: a survey whose reference names none of them
  // (floor 999) is refused here (BuildSurveyTrack finds no sample), not
  // stored to fail every later solve.
  TrackOptions check = topt;
  for (const store::FloorInfo& f : floors) check.floors.push_back(f.index);
  const SurveyTrack track = BuildSurveyTrack(log, check, &enu);

  store::SurveyImportOptions io;
  io.name = a.name;
  if (a.floor != std::numeric_limits<int>::min()) io.floor_index = a.floor;
  if (!a.device.empty()) {
    if (IsRegularFile(a.device)) {
      const DeviceProfile p = LoadDeviceProfile(a.device);  // validates
      const std::string text = ReadText(a.device);
      std::string name = p.device;
      if (name.empty()) {
        const std::size_t slash = a.device.find_last_of('/');
        name = slash == std::string::npos ? a.device : a.device.substr(slash + 1);
      }
      for (const store::DeviceRecord& d : db.ListDevices())
        if (d.name == name) {
          io.device_id = d.id;
          if (d.profile_json != text) {
            db.UpdateDeviceProfile(d.id, text);
            std::fprintf(stderr, "magmap: device '%s': profile replaced by %s\n", name.c_str(),
                         a.device.c_str());
          }
        }
      if (!io.device_id) io.device_id = db.AddDevice({name, "", text});
    } else {
      for (const store::DeviceRecord& d : db.ListDevices())
        if (d.name == a.device) {
          // The solve reads it (LoadTrack): refuse a profile it cannot use
          // now, not at every later solve.
          (void)DeviceProfileFromJson(d.profile_json, "device '" + d.name + "'");
          io.device_id = d.id;
        }
      if (!io.device_id)
        throw InputError("", 0, "--device",
                         "'" + a.device + "' is neither a profile file nor a device of the site");
    }
  }
  nlohmann::json notes = {{kNotesKey, 1},
                          {"frame", MagFrameName(track.frame)},
                          {"reference", ReferenceKindName(kind)},
                          {"mounting_offset_deg", a.mounting_offset_deg}};
  if (!a.reference.empty()) notes["reference_file"] = a.reference;
  io.notes = notes.dump();
  const std::int64_t id = db.ImportSurvey(log, io);

  if (a.json) {
    PrintJson({{"survey_id", id},
               {"frame", MagFrameName(track.frame)},
               {"reference", ReferenceKindName(kind)},
               {"mag_samples", track.stats.mag_samples},
               {"samples_with_position", track.stats.used_samples},
               {"samples_without_position", track.stats.no_position},
               {"windows", track.samples.size()},
               {"heading_observations", track.headings.size()},
               {"mag_noise_uT", JsonNumber(track.mag_noise_uT)},
               {"duration_s", log.Duration_s()}});
    return;
  }
  fmt::print("survey {} imported: {} frame, {} reference, {} of {} magnetometer samples "
             "with a position, {} windows, {} heading observations, noise {:.2f} uT\n",
             id, MagFrameName(track.frame), ReferenceKindName(kind), track.stats.used_samples,
             track.stats.mag_samples, track.samples.size(), track.headings.size(),
             track.mag_noise_uT);
}

// ---- map solve ---------------------------------------------------------------

struct SolveArgs {
  std::string db;
  std::vector<int> floors;
  std::vector<std::int64_t> surveys;
  std::string config;
  std::string label;
  std::string model;
  bool json = false;
  bool quiet = false;
};

void PrintReport(const MapSolveSummary& s, std::int64_t version) {
  fmt::print("map version {}: {} nodes, {} windows ({} samples), {} iterations, {:.2f} s\n",
             version, s.nodes, s.windows, s.samples, s.iterations, s.total_time_s);
  PrintSolveReport(s);
}

void RunSolve(const SolveArgs& a) {
  store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const store::SiteInfo site = db.GetSite();
  const std::vector<store::FloorInfo> all_floors = db.ListFloors();
  std::vector<FloorGridSpec> floors;
  for (const store::FloorInfo& f : all_floors)
    if (a.floors.empty() || std::find(a.floors.begin(), a.floors.end(), f.index) != a.floors.end())
      floors.push_back({f.index, f.height_m, f.grid});
  for (int f : a.floors) db.GetFloor(f);  // InputError when the site has no such floor

  SolveConfig cfg;
  if (!a.config.empty()) ApplyConfig(a.config, &cfg);
  // Each declared place (a current, a column) on a floor of the site and
  // inside that floor's grid, else the error at its line (before any
  // survey is loaded; floors not solved now included).
  const auto check_places = [&](const char* key, const auto& places,
                                const std::vector<std::size_t>& lines) {
    for (std::size_t k = 0; k < places.size(); ++k) {
      const auto& c = places[k];
      const auto f = std::find_if(all_floors.begin(), all_floors.end(),
                                  [&](const store::FloorInfo& fi) { return fi.index == c.floor_index; });
      if (f == all_floors.end())
        throw InputError(a.config, lines[k], fmt::format("{}[{}]", key, k),
                         fmt::format("floor {}: the site has no such floor", c.floor_index));
      if (!f->grid.Contains(Eigen::Vector2d(c.east_m, c.north_m)))
        throw InputError(a.config, lines[k], fmt::format("{}[{}]", key, k),
                         fmt::format("({:g}, {:g}) lies outside the grid of floor {}", c.east_m,
                                     c.north_m, c.floor_index));
    }
  };
  check_places("vertical_currents", cfg.solver.vertical_currents, cfg.current_lines);
  check_places("magnetic_columns", cfg.solver.magnetic_columns, cfg.column_lines);
  // Columns need the joint solve (MapSolverOptions::magnetic_columns), and
  // with linear_solver auto any solved floor beyond tile_above_nodes makes
  // the whole solve tiled: the solver's refusal, at the line of the first
  // column it would fit.
  if (const int k = ColumnRefusedByTiling(cfg.solver, floors); k >= 0) {
    const auto largest = std::max_element(floors.begin(), floors.end(), [](const auto& x, const auto& y) {
      return x.grid.NodeCount() < y.grid.NodeCount();
    });
    const std::size_t ku = static_cast<std::size_t>(k);
    throw InputError(a.config, cfg.column_lines[ku], fmt::format("magnetic_columns[{}]", k),
                     fmt::format("declared columns need the joint solve, and floor {} has {} "
                                 "nodes (beyond tile_above_nodes {}: solved in tiles)",
                                 largest->floor_index, largest->grid.NodeCount(),
                                 cfg.solver.tile_above_nodes));
  }
  SetFloorHeights(all_floors, &cfg.track);
  for (const FloorGridSpec& f : floors) cfg.track.floors.push_back(f.floor_index);
  // Windows at most a quarter of the finest grid spacing long.
  double spacing = std::numeric_limits<double>::infinity();
  for (const FloorGridSpec& f : floors) spacing = std::min(spacing, f.grid.spacing_m);
  if (a.config.empty() || cfg.track.window_max_move_m == TrackOptions{}.window_max_move_m)
    cfg.track.window_max_move_m = std::min(cfg.track.window_max_move_m, 0.25 * spacing);

  const LocalEnu enu(site.origin);
  std::vector<SurveyTrack> tracks;
  std::vector<std::int64_t> used;
  for (const store::SurveyRecord& rec : db.ListSurveys()) {
    if (!a.surveys.empty()) {
      if (std::find(a.surveys.begin(), a.surveys.end(), rec.id) == a.surveys.end()) continue;
    } else if (rec.floor_index && !a.floors.empty() &&
               std::find(a.floors.begin(), a.floors.end(), *rec.floor_index) == a.floors.end()) {
      continue;
    }
    if (!a.quiet) std::fprintf(stderr, "magmap: preparing survey %lld '%s'\n",
                               static_cast<long long>(rec.id), rec.name.c_str());
    tracks.push_back(LoadTrack(db, rec, enu, cfg.track));
    used.push_back(rec.id);
  }
  for (std::int64_t id : a.surveys) db.GetSurvey(id);  // InputError for an unknown id
  if (tracks.empty()) throw InputError(a.db, 0, "surveys", "the site has no survey to solve from");

  const GeomagneticModel model = LoadModel(a.model);
  const double year = DecimalYear(site.date);
  WarnIfOutsideValidity(model, year);
  const Eigen::Vector3d wmm =
      model.Evaluate(site.origin.lat_deg, site.origin.lon_deg, site.origin.height_m, year)
          .FieldEnu_uT();

  if (!a.quiet)
    cfg.solver.progress = [](const SolveIteration& it) {
      std::fprintf(stderr, "magmap: solve stage %d iteration %3d  cost %.6e  |gradient| %.3e  %.2f s\n",
                   it.stage, it.iteration, it.cost, it.gradient_max_norm, it.elapsed_s);
    };
  const MapSolution sol = SolveSurveyMap(tracks, floors, wmm, cfg.solver);

  store::MapWrite w;
  w.map = sol.map;
  w.map.origin = site.origin;
  w.label = a.label;
  w.solver_settings_json = SettingsJson(cfg).dump();
  nlohmann::json report = SolveReportJson(sol.summary);
  report["wmm_field_enu_uT"] = {wmm.x(), wmm.y(), wmm.z()};
  w.statistics_json = report.dump();
  w.survey_ids = used;
  const std::int64_t version = db.WriteMap(w);
  if (a.json) {
    report["version"] = version;
    PrintJson(report);
    return;
  }
  PrintReport(sol.summary, version);
}

}  // namespace

void AddSurveyCommand(CLI::App& app) {
  CLI::App* survey = app.add_subcommand("survey", "Import survey tracks into a site database");
  survey->require_subcommand(1);
  auto a = std::make_shared<ImportArgs>();
  CLI::App* imp = survey->add_subcommand(
      "import", "Store a survey log (with its reference positions) in the site database");
  imp->add_option("DB", a->db, "Site database file")->required();
  imp->add_option("LOG", a->log, "Sensor log (any format magmap reads)")->required();
  imp->add_option("--floor", a->floor, "Floor the survey walked (default: from the reference or "
                                       "the barometer)");
  imp->add_option("--device", a->device,
                  "Device profile JSON (magmap calibrate --out) or the name of a site device");
  imp->add_option("--reference", a->reference,
                  "Ground-truth trajectory CSV: t_s with east_m,north_m or lat_deg,lon_deg "
                  "[,floor] (replaces the log's reference points)");
  imp->add_option("--reference-kind", a->reference_kind,
                  "auto, trajectory, checkpoints or gnss (default: auto)");
  imp->add_option("--format", a->format, "Log format (default: auto)");
  imp->add_option("--column-map", a->column_map, "YAML column map for --format columns");
  imp->add_option("--frame", a->frame,
                  "Magnetometer frame: body (device axes), world (already in ENU), auto "
                  "(world when the log has no gyro)");
  imp->add_option("--name", a->name, "Survey name (default: the log's file name)");
  imp->add_option("--mounting-offset-deg", a->mounting_offset_deg,
                  "Walking direction minus the device's forward-axis azimuth (deg)");
  imp->add_flag("--json", a->json, "Print one JSON object");
  imp->callback([a] { RunImport(*a); });
}

void AddMapSolveCommand(CLI::App& app) {
  CLI::App* map = app.get_subcommand("map");
  auto a = std::make_shared<SolveArgs>();
  CLI::App* solve = map->add_subcommand(
      "solve", "Solve the magnetic map from the site's surveys and store it as a new version");
  solve->add_option("DB", a->db, "Site database file")->required();
  solve->add_option("--floor", a->floors, "Only these floors (default: all)");
  solve->add_option("--survey", a->surveys, "Only these survey ids (default: all on the floors)");
  solve->add_option("--config", a->config, "Solver options (YAML mapping; docs/ARCHITECTURE.md)");
  solve->add_option("--label", a->label, "Label of the new map version");
  solve->add_option("--model", a->model,
                    "Geomagnetic model COF file (default: the shipped WMM2025)");
  solve->add_flag("--json", a->json, "Print the solve report as one JSON object");
  solve->add_flag("--quiet", a->quiet, "No progress on stderr");
  solve->callback([a] { RunSolve(*a); });
}

}  // namespace magmap::cli
