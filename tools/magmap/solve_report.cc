// The map solve report: the statistics JSON of a map version and its text
// (solve_report.h).
#include "solve_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.h"
#include "magmap/mapper/survey_track.h"

namespace magmap::cli {
namespace {

// The reader's refusal: SolveReportFromJson turns it into nullopt.
struct NotAReport : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The member `key` of j, or nullptr when absent or null; NotAReport when
// `is_kind` (one of nlohmann's is_* tests) refuses it.
using KindTest = bool (nlohmann::json::*)() const noexcept;
const nlohmann::json* MemberOf(const nlohmann::json& j, const char* key, KindTest is_kind) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return nullptr;
  if (!((*it).*is_kind)()) throw NotAReport(key);
  return &*it;
}

// A number: NaN when absent or null.
double NumberAt(const nlohmann::json& j, const char* key) {
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_number);
  return m != nullptr ? m->get<double>() : NAN;
}

// A count: 0 when absent; negative or fractional is no report (nlohmann's
// get<size_t> would wrap or overflow).
std::size_t CountAt(const nlohmann::json& j, const char* key) {
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_number_unsigned);
  return m != nullptr ? m->get<std::size_t>() : 0;
}

// An integer within int (a floor index, an iteration count).
int IntAt(const nlohmann::json& j, const char* key, int fallback) {
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_number_integer);
  if (m == nullptr) return fallback;
  const std::int64_t v = m->get<std::int64_t>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) throw NotAReport(key);
  return static_cast<int>(v);
}

std::string TextAt(const nlohmann::json& j, const char* key) {
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_string);
  return m != nullptr ? m->get<std::string>() : std::string();
}

bool FlagAt(const nlohmann::json& j, const char* key) {
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_boolean);
  return m != nullptr && m->get<bool>();
}

// An array (empty when absent) and an object (empty when absent).
const nlohmann::json& ArrayAt(const nlohmann::json& j, const char* key) {
  static const nlohmann::json kEmpty = nlohmann::json::array();
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_array);
  return m != nullptr ? *m : kEmpty;
}
const nlohmann::json& ObjectAt(const nlohmann::json& j, const char* key) {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  const nlohmann::json* m = MemberOf(j, key, &nlohmann::json::is_object);
  return m != nullptr ? *m : kEmpty;
}
// An element of an array that must be an object.
const nlohmann::json& AsObject(const nlohmann::json& e, const char* what) {
  if (!e.is_object()) throw NotAReport(what);
  return e;
}

// Numbers of an array member, null as NaN.
std::vector<double> NumbersAt(const nlohmann::json& j, const char* key) {
  std::vector<double> v;
  for (const nlohmann::json& x : ArrayAt(j, key)) {
    if (x.is_null()) {
      v.push_back(NAN);
    } else if (x.is_number()) {
      v.push_back(x.get<double>());
    } else {
      throw NotAReport(key);
    }
  }
  return v;
}

Eigen::Vector3d VectorAt(const nlohmann::json& j, const char* key) {
  if (!j.contains(key)) return Eigen::Vector3d::Zero();
  const std::vector<double> v = NumbersAt(j, key);
  if (v.size() != 3) throw NotAReport(key);
  return {v[0], v[1], v[2]};
}

nlohmann::json Numbers(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(JsonNumber(x));
  return a;
}
nlohmann::json Numbers(const Eigen::Vector3d& v) { return Numbers(std::vector<double>{v.x(), v.y(), v.z()}); }

}  // namespace

nlohmann::json SolveReportJson(const MapSolveSummary& s) {
  nlohmann::json tracks = nlohmann::json::array();
  for (const TrackSolution& t : s.tracks) {
    nlohmann::json j = {{"survey_id", t.id},
                        {"name", t.name},
                        {"frame", MagFrameName(t.frame)},
                        {"windows", t.windows},
                        {"samples", t.samples},
                        {"rms_before_uT", JsonNumber(t.rms_before_uT)},
                        {"rms_after_uT", JsonNumber(t.rms_after_uT)},
                        {"outlier_share", JsonNumber(t.outlier_share)}};
    if (t.frame == MagFrame::kBody) {
      j["heading_observations"] = t.heading_observations;
      j["heading_offset_deg"] = JsonNumber(t.heading_offset_deg);
      j["heading_residual_rms_deg"] = JsonNumber(t.heading_residual_rms_deg);
      j["mean_gyro_bias_deg_s"] = JsonNumber(t.mean_gyro_bias_deg_s);
      j["gyro_bias_deg_s"] = Numbers(t.gyro_bias_deg_s);
      j["knot_t_s"] = Numbers(t.knot_t_s);
      j["iron_estimated"] = t.iron_estimated;
      j["hard_iron_uT"] = Numbers(t.hard_iron_uT);
      nlohmann::json S = nlohmann::json::array();
      for (int r = 0; r < 3; ++r) S.push_back(Numbers(Eigen::Vector3d(t.soft_iron.row(r).transpose())));
      j["soft_iron"] = S;
      nlohmann::json episodes = nlohmann::json::array();
      for (const EpisodeSolution& e : t.episodes)
        episodes.push_back({{"t_begin_s", JsonNumber(e.t_begin_s)},
                            {"t_end_s", JsonNumber(e.t_end_s)},
                            {"windows", e.windows},
                            {"offset_body_uT", Numbers(e.offset_body_uT)}});
      j["episodes"] = episodes;
    }
    tracks.push_back(j);
  }
  nlohmann::json currents = nlohmann::json::array();
  for (const VerticalCurrent& c : s.currents)
    currents.push_back({{"floor", c.at.floor_index},
                        {"east_m", JsonNumber(c.at.east_m)},
                        {"north_m", JsonNumber(c.at.north_m)},
                        {"current_A", JsonNumber(c.current_A)},
                        {"cells", c.cells}});
  nlohmann::json columns = nlohmann::json::array();
  for (const MagneticColumn& c : s.columns)
    columns.push_back({{"floor", c.at.floor_index},
                       {"east_m", JsonNumber(c.at.east_m)},
                       {"north_m", JsonNumber(c.at.north_m)},
                       {"bottom_m", JsonNumber(c.at.bottom_m)},
                       {"top_m", JsonNumber(c.at.top_m)},
                       {"moment_Am2", Numbers(c.moment_Am2)}});
  nlohmann::json coverage = nlohmann::json::array();
  for (const FloorSurveyCoverage& c : s.coverage)
    coverage.push_back({{"floor", c.floor_index},
                        {"nodes", c.nodes},
                        {"p50_m", JsonNumber(c.p50_m)},
                        {"p90_m", JsonNumber(c.p90_m)}});
  return {{"success", s.success},
          {"message", s.message},
          {"linear_solver", s.linear_solver},
          {"iterations", s.iterations},
          {"initial_cost", JsonNumber(s.initial_cost)},
          {"final_cost", JsonNumber(s.final_cost)},
          {"rms_before_uT", JsonNumber(s.rms_before_uT)},
          {"rms_after_uT", JsonNumber(s.rms_after_uT)},
          {"outlier_share", JsonNumber(s.outlier_share)},
          {"dropped_windows", s.dropped_windows},
          {"episodes", s.episodes},
          {"episode_windows", s.episode_windows},
          {"curvature_roughness_uT_per_m", JsonNumber(s.curvature_roughness_uT_per_m)},
          {"roughness_candidates_uT_per_m", Numbers(s.roughness_candidates_uT_per_m)},
          {"roughness_holdout_scores", Numbers(s.roughness_holdout_scores)},
          {"roughness_note", s.roughness_note},
          {"currents", currents},
          {"columns", columns},
          {"coverage", coverage},
          {"nodes", s.nodes},
          {"windows", s.windows},
          {"samples", s.samples},
          {"residual_blocks", s.residual_blocks},
          {"mounting_offset_deg", JsonNumber(s.mounting_offset_deg)},
          {"time_s",
           {{"setup", JsonNumber(s.setup_time_s)},
            {"solve", JsonNumber(s.solve_time_s)},
            {"layers", JsonNumber(s.layers_time_s)},
            {"total", JsonNumber(s.total_time_s)}}},
          {"tracks", tracks}};
}

std::optional<MapSolveSummary> SolveReportFromJson(const nlohmann::json& j) {
  // A solve report has at least these; anything else is not one.
  if (!j.is_object() || !j.contains("nodes") || !j.contains("windows") || !j.contains("tracks"))
    return std::nullopt;
  try {
    MapSolveSummary s;
    s.success = FlagAt(j, "success");
    s.message = TextAt(j, "message");
    s.linear_solver = TextAt(j, "linear_solver");
    s.iterations = IntAt(j, "iterations", 0);
    s.initial_cost = NumberAt(j, "initial_cost");
    s.final_cost = NumberAt(j, "final_cost");
    s.rms_before_uT = NumberAt(j, "rms_before_uT");
    s.rms_after_uT = NumberAt(j, "rms_after_uT");
    s.outlier_share = NumberAt(j, "outlier_share");
    s.dropped_windows = CountAt(j, "dropped_windows");
    s.episodes = CountAt(j, "episodes");
    s.episode_windows = CountAt(j, "episode_windows");
    s.curvature_roughness_uT_per_m = NumberAt(j, "curvature_roughness_uT_per_m");
    s.roughness_candidates_uT_per_m = NumbersAt(j, "roughness_candidates_uT_per_m");
    s.roughness_holdout_scores = NumbersAt(j, "roughness_holdout_scores");
    s.roughness_note = TextAt(j, "roughness_note");
    for (const nlohmann::json& e : ArrayAt(j, "currents")) {
      const nlohmann::json& c = AsObject(e, "currents");
      VerticalCurrent v;
      v.at.floor_index = IntAt(c, "floor", 0);
      v.at.east_m = NumberAt(c, "east_m");
      v.at.north_m = NumberAt(c, "north_m");
      v.current_A = NumberAt(c, "current_A");
      v.cells = CountAt(c, "cells");
      s.currents.push_back(v);
    }
    for (const nlohmann::json& e : ArrayAt(j, "columns")) {
      const nlohmann::json& c = AsObject(e, "columns");
      MagneticColumn m;
      m.at.floor_index = IntAt(c, "floor", 0);
      m.at.east_m = NumberAt(c, "east_m");
      m.at.north_m = NumberAt(c, "north_m");
      m.at.bottom_m = NumberAt(c, "bottom_m");
      m.at.top_m = NumberAt(c, "top_m");
      m.moment_Am2 = VectorAt(c, "moment_Am2");
      s.columns.push_back(m);
    }
    for (const nlohmann::json& e : ArrayAt(j, "coverage")) {
      const nlohmann::json& c = AsObject(e, "coverage");
      FloorSurveyCoverage v;
      v.floor_index = IntAt(c, "floor", 0);
      v.nodes = CountAt(c, "nodes");
      v.p50_m = NumberAt(c, "p50_m");
      v.p90_m = NumberAt(c, "p90_m");
      s.coverage.push_back(v);
    }
    s.nodes = CountAt(j, "nodes");
    s.windows = CountAt(j, "windows");
    s.samples = CountAt(j, "samples");
    s.residual_blocks = CountAt(j, "residual_blocks");
    s.mounting_offset_deg = NumberAt(j, "mounting_offset_deg");
    const nlohmann::json& time = ObjectAt(j, "time_s");
    s.setup_time_s = NumberAt(time, "setup");
    s.solve_time_s = NumberAt(time, "solve");
    s.layers_time_s = NumberAt(time, "layers");
    s.total_time_s = NumberAt(time, "total");
    for (const nlohmann::json& e : ArrayAt(j, "tracks")) {
      const nlohmann::json& tj = AsObject(e, "tracks");
      TrackSolution t;
      const nlohmann::json* id = MemberOf(tj, "survey_id", &nlohmann::json::is_number_integer);
      t.id = id != nullptr ? id->get<std::int64_t>() : 0;
      t.name = TextAt(tj, "name");
      t.frame = TextAt(tj, "frame") == "world" ? MagFrame::kWorld : MagFrame::kBody;
      t.windows = CountAt(tj, "windows");
      t.samples = CountAt(tj, "samples");
      t.rms_before_uT = NumberAt(tj, "rms_before_uT");
      t.rms_after_uT = NumberAt(tj, "rms_after_uT");
      t.outlier_share = NumberAt(tj, "outlier_share");
      if (t.frame == MagFrame::kBody) {
        t.heading_observations = CountAt(tj, "heading_observations");
        t.heading_offset_deg = NumberAt(tj, "heading_offset_deg");
        t.heading_residual_rms_deg = NumberAt(tj, "heading_residual_rms_deg");
        t.mean_gyro_bias_deg_s = NumberAt(tj, "mean_gyro_bias_deg_s");
        t.iron_estimated = FlagAt(tj, "iron_estimated");
        t.hard_iron_uT = VectorAt(tj, "hard_iron_uT");
        for (const nlohmann::json& ee : ArrayAt(tj, "episodes")) {
          const nlohmann::json& ej = AsObject(ee, "episodes");
          EpisodeSolution ep;
          ep.t_begin_s = NumberAt(ej, "t_begin_s");
          ep.t_end_s = NumberAt(ej, "t_end_s");
          ep.windows = CountAt(ej, "windows");
          ep.offset_body_uT = VectorAt(ej, "offset_body_uT");
          t.episodes.push_back(ep);
        }
      }
      s.tracks.push_back(std::move(t));
    }
    return s;
  } catch (const std::exception&) {  // NotAReport; nlohmann's errors
    return std::nullopt;
  }
}

std::optional<MapSolveSummary> SolveReportFromText(const std::string& text) {
  return SolveReportFromJson(nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false));
}

// The 90th percentile of the survey's coverage above which its lines are
// more than ~1.5 m apart (0.45 x 1.5 m = 0.675 m, rounded).
constexpr double kSparseCoverageP90_m = 0.7;

void PrintSolveReport(const MapSolveSummary& s) {
  fmt::print("  residual RMS {:.3f} -> {:.3f} uT per axis; robust-loss outliers {:.1f} %, "
             "{} windows dropped, {} kept in {} disturbance episodes\n",
             s.rms_before_uT, s.rms_after_uT, 100.0 * s.outlier_share, s.dropped_windows,
             s.episode_windows, s.episodes);
  fmt::print("  solver {}: {}\n", s.linear_solver, s.message);
  if (!s.roughness_candidates_uT_per_m.empty())
    fmt::print("  curvature roughness {:.3g} uT/m by hold-out ({} candidates from {:.3g} to "
               "{:.3g})\n",
               s.curvature_roughness_uT_per_m, s.roughness_candidates_uT_per_m.size(),
               *std::min_element(s.roughness_candidates_uT_per_m.begin(),
                                 s.roughness_candidates_uT_per_m.end()),
               *std::max_element(s.roughness_candidates_uT_per_m.begin(),
                                 s.roughness_candidates_uT_per_m.end()));
  if (!s.roughness_note.empty()) fmt::print("  roughness by hold-out: {}\n", s.roughness_note);
  for (const VerticalCurrent& c : s.currents)
    fmt::print("  vertical current at ({:.2f}, {:.2f}) m on floor {}: the map holds {:.1f} A {} "
               "({} cells without the curl-free term)\n",
               c.at.east_m, c.at.north_m, c.at.floor_index, std::abs(c.current_A),
               c.current_A >= 0.0 ? "up" : "down", c.cells);
  if (!s.columns.empty()) {
    // One line for all of them (a building has tens): the spread of the
    // moments the solve gave them; `--json` has each.
    std::vector<double> m, up;
    for (const MagneticColumn& c : s.columns) {
      m.push_back(c.moment_Am2.norm());
      up.push_back(c.moment_Am2.z());
    }
    std::sort(m.begin(), m.end());
    std::sort(up.begin(), up.end());
    fmt::print("  magnetic columns: {} fitted, |moment| median {:.0f} A m^2 ({:.0f} to {:.0f}), "
               "vertical moment median {:.0f} A m^2\n",
               m.size(), m[m.size() / 2], m.front(), m.back(), up[up.size() / 2]);
  }
  // Lines walked s apart leave the middle s/2 from a sample (90th
  // percentile ~0.45 s). Between lines more than ~1.5 m apart the map is
  // interpolated over what the slabs' and furniture's steel put there
  // (docs/ARCHITECTURE.md, Map matching, session 13: 2.5 m apart, 0.73 uT
  // of |F| error midway in the demo building; 1.25 m apart, 0.30 uT).
  for (const FloorSurveyCoverage& c : s.coverage) {
    if (c.nodes == 0) continue;
    fmt::print("  survey coverage of floor {}: half the surveyed area within {:.2f} m of a sample, "
               "90 % within {:.2f} m{}\n",
               c.floor_index, c.p50_m, c.p90_m,
               c.p90_m > kSparseCoverageP90_m
                   ? " (lines about " + fmt::format("{:.1f}", c.p90_m / 0.45) +
                         " m apart or gaps as wide: the map between them is interpolated; walk lines "
                         "at most 1.5 m apart where routes pass between them)"
                   : std::string());
  }
  for (const TrackSolution& t : s.tracks) {
    fmt::print("  survey {} '{}' ({}): {} windows, RMS {:.3f} -> {:.3f} uT, outliers {:.1f} %",
               t.id, t.name, MagFrameName(t.frame), t.windows, t.rms_before_uT, t.rms_after_uT,
               100.0 * t.outlier_share);
    if (t.frame == MagFrame::kBody)
      fmt::print(", heading offset {:.2f} deg, gyro bias {:.4f} deg/s (mean), hard iron "
                 "({:.2f}, {:.2f}, {:.2f}) uT{}",
                 t.heading_offset_deg, t.mean_gyro_bias_deg_s, t.hard_iron_uT.x(),
                 t.hard_iron_uT.y(), t.hard_iron_uT.z(), t.iron_estimated ? " estimated" : "");
    fmt::print("\n");
  }
}

}  // namespace magmap::cli
