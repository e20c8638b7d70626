#include "solve_report.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.h"
#include "magmap/mapper/survey_track.h"

namespace magmap::cli {
namespace {


// A number member: NaN when absent or null; throws on another type.
double NumberAt(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return NAN;
  return it->get<double>();
}

template <typename T>
T ValueAt(const nlohmann::json& j, const char* key, T fallback) {
  const auto it = j.find(key);
  return it == j.end() || it->is_null() ? fallback : it->get<T>();
}

Eigen::Vector3d VectorAt(const nlohmann::json& j, const char* key) {
  const std::vector<double> v = ValueAt<std::vector<double>>(j, key, {0.0, 0.0, 0.0});
  if (v.size() != 3) throw std::invalid_argument(std::string(key) + " is not a 3-vector");
  return {v[0], v[1], v[2]};
}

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
                        {"outlier_share", t.outlier_share}};
    if (t.frame == MagFrame::kBody) {
      j["heading_observations"] = t.heading_observations;
      j["heading_offset_deg"] = t.heading_offset_deg;
      j["heading_residual_rms_deg"] = JsonNumber(t.heading_residual_rms_deg);
      j["mean_gyro_bias_deg_s"] = t.mean_gyro_bias_deg_s;
      j["gyro_bias_deg_s"] = t.gyro_bias_deg_s;
      j["knot_t_s"] = t.knot_t_s;
      j["iron_estimated"] = t.iron_estimated;
      j["hard_iron_uT"] = {t.hard_iron_uT.x(), t.hard_iron_uT.y(), t.hard_iron_uT.z()};
      nlohmann::json S = nlohmann::json::array();
      for (int r = 0; r < 3; ++r) S.push_back({t.soft_iron(r, 0), t.soft_iron(r, 1), t.soft_iron(r, 2)});
      j["soft_iron"] = S;
      nlohmann::json episodes = nlohmann::json::array();
      for (const EpisodeSolution& e : t.episodes)
        episodes.push_back({{"t_begin_s", e.t_begin_s},
                            {"t_end_s", e.t_end_s},
                            {"windows", e.windows},
                            {"offset_body_uT",
                             {e.offset_body_uT.x(), e.offset_body_uT.y(), e.offset_body_uT.z()}}});
      j["episodes"] = episodes;
    }
    tracks.push_back(j);
  }
  nlohmann::json currents = nlohmann::json::array();
  for (const VerticalCurrent& c : s.currents)
    currents.push_back({{"floor", c.at.floor_index},
                        {"east_m", c.at.east_m},
                        {"north_m", c.at.north_m},
                        {"current_A", c.current_A},
                        {"cells", c.cells}});
  return {{"success", s.success},
          {"message", s.message},
          {"linear_solver", s.linear_solver},
          {"iterations", s.iterations},
          {"initial_cost", JsonNumber(s.initial_cost)},
          {"final_cost", JsonNumber(s.final_cost)},
          {"rms_before_uT", JsonNumber(s.rms_before_uT)},
          {"rms_after_uT", JsonNumber(s.rms_after_uT)},
          {"outlier_share", s.outlier_share},
          {"dropped_windows", s.dropped_windows},
          {"episodes", s.episodes},
          {"episode_windows", s.episode_windows},
          {"curvature_roughness_uT_per_m", JsonNumber(s.curvature_roughness_uT_per_m)},
          {"roughness_candidates_uT_per_m", s.roughness_candidates_uT_per_m},
          {"roughness_holdout_scores", s.roughness_holdout_scores},
          {"roughness_note", s.roughness_note},
          {"currents", currents},
          {"nodes", s.nodes},
          {"windows", s.windows},
          {"samples", s.samples},
          {"residual_blocks", s.residual_blocks},
          {"mounting_offset_deg", s.mounting_offset_deg},
          {"time_s",
           {{"setup", s.setup_time_s},
            {"solve", s.solve_time_s},
            {"layers", s.layers_time_s},
            {"total", s.total_time_s}}},
          {"tracks", tracks}};
}

std::optional<MapSolveSummary> SolveReportFromJson(const nlohmann::json& j) {
  // A solve report has at least these; anything else is not one.
  if (!j.is_object() || !j.contains("nodes") || !j.contains("windows") || !j.contains("tracks"))
    return std::nullopt;
  try {
    MapSolveSummary s;
    s.success = ValueAt(j, "success", false);
    s.message = ValueAt<std::string>(j, "message", "");
    s.linear_solver = ValueAt<std::string>(j, "linear_solver", "");
    s.iterations = ValueAt(j, "iterations", 0);
    s.initial_cost = NumberAt(j, "initial_cost");
    s.final_cost = NumberAt(j, "final_cost");
    s.rms_before_uT = NumberAt(j, "rms_before_uT");
    s.rms_after_uT = NumberAt(j, "rms_after_uT");
    s.outlier_share = ValueAt(j, "outlier_share", 0.0);
    s.dropped_windows = ValueAt<std::size_t>(j, "dropped_windows", 0);
    s.episodes = ValueAt<std::size_t>(j, "episodes", 0);
    s.episode_windows = ValueAt<std::size_t>(j, "episode_windows", 0);
    s.curvature_roughness_uT_per_m = NumberAt(j, "curvature_roughness_uT_per_m");
    s.roughness_candidates_uT_per_m = ValueAt<std::vector<double>>(j, "roughness_candidates_uT_per_m", {});
    s.roughness_holdout_scores = ValueAt<std::vector<double>>(j, "roughness_holdout_scores", {});
    s.roughness_note = ValueAt<std::string>(j, "roughness_note", "");
    for (const nlohmann::json& c : ValueAt(j, "currents", nlohmann::json::array())) {
      VerticalCurrent v;
      v.at.floor_index = ValueAt(c, "floor", 0);
      v.at.east_m = NumberAt(c, "east_m");
      v.at.north_m = NumberAt(c, "north_m");
      v.current_A = NumberAt(c, "current_A");
      v.cells = ValueAt<std::size_t>(c, "cells", 0);
      s.currents.push_back(v);
    }
    s.nodes = ValueAt<std::size_t>(j, "nodes", 0);
    s.windows = ValueAt<std::size_t>(j, "windows", 0);
    s.samples = ValueAt<std::size_t>(j, "samples", 0);
    s.residual_blocks = ValueAt<std::size_t>(j, "residual_blocks", 0);
    s.mounting_offset_deg = ValueAt(j, "mounting_offset_deg", 0.0);
    const nlohmann::json time = ValueAt(j, "time_s", nlohmann::json::object());
    s.setup_time_s = ValueAt(time, "setup", 0.0);
    s.solve_time_s = ValueAt(time, "solve", 0.0);
    s.layers_time_s = ValueAt(time, "layers", 0.0);
    s.total_time_s = ValueAt(time, "total", 0.0);
    for (const nlohmann::json& tj : j.at("tracks")) {
      TrackSolution t;
      t.id = ValueAt<std::int64_t>(tj, "survey_id", 0);
      t.name = ValueAt<std::string>(tj, "name", "");
      const std::string frame = ValueAt<std::string>(tj, "frame", "body");
      t.frame = frame == "world" ? MagFrame::kWorld : MagFrame::kBody;
      t.windows = ValueAt<std::size_t>(tj, "windows", 0);
      t.samples = ValueAt<std::size_t>(tj, "samples", 0);
      t.rms_before_uT = NumberAt(tj, "rms_before_uT");
      t.rms_after_uT = NumberAt(tj, "rms_after_uT");
      t.outlier_share = ValueAt(tj, "outlier_share", 0.0);
      if (t.frame == MagFrame::kBody) {
        t.heading_observations = ValueAt<std::size_t>(tj, "heading_observations", 0);
        t.heading_offset_deg = ValueAt(tj, "heading_offset_deg", 0.0);
        t.heading_residual_rms_deg = NumberAt(tj, "heading_residual_rms_deg");
        t.mean_gyro_bias_deg_s = ValueAt(tj, "mean_gyro_bias_deg_s", 0.0);
        t.iron_estimated = ValueAt(tj, "iron_estimated", false);
        t.hard_iron_uT = VectorAt(tj, "hard_iron_uT");
        for (const nlohmann::json& e : ValueAt(tj, "episodes", nlohmann::json::array())) {
          EpisodeSolution ep;
          ep.t_begin_s = ValueAt(e, "t_begin_s", 0.0);
          ep.t_end_s = ValueAt(e, "t_end_s", 0.0);
          ep.windows = ValueAt<std::size_t>(e, "windows", 0);
          ep.offset_body_uT = VectorAt(e, "offset_body_uT");
          t.episodes.push_back(ep);
        }
      }
      s.tracks.push_back(std::move(t));
    }
    return s;
  } catch (const std::exception&) {  // nlohmann's type errors, the 3-vector check
    return std::nullopt;
  }
}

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
