// Benchmark of map-aided navigation on real logs, section "Map matching
// (real logs)": the IPIN 2023 Track 3 training trials (Museum
// Industriekultur, Nuremberg; ../shared/data/real/ipin2023_t3). Issue #9
// asks to map one log's floor from its own walk and navigate another log of
// the same floor with the map, and to report the IPIN score (75th
// percentile of the horizontal error at the POSI points, +15 m per wrong
// floor) with and without the map.
//
// Flow, as `magmap site create` + `survey import` + `map solve` + `navigate
// --site` do it (library calls, no files):
//   survey   Trial01 (floor 0, 101 m loop) and Trial21 (basement -2, 51 m
//            loop): their POSI points are the reference (checkpoints at known
//            times, the gyro's dead reckoning between them adjusted to pass
//            through them: mapper/reference_trajectory.h); the magnetometer is
//            Android's calibrated stream (hard iron already removed; the
//            solve estimates what remains). One 1-m grid per floor over the
//            survey's extent.
//   navigate Trial51 (floors 0 / -1 / -2, stairs), started at its first POSI
//            with no GNSS, three ways: no map; the map for the compass
//            (MapFieldReference); the map for the compass plus map matching
//            (MatchToMap). The mezzanine (-1) has no map: the WMM serves it.
// The ENU origin is Trial01's first POSI. The POSI points after the first
// are the truth only.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include "bench_registry.h"
#include "bench_tracks.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/navcore/map_field_reference.h"
#include "magmap/navcore/map_matcher.h"
#include "magmap/navcore/navigator.h"
#include "magmap/navcore/time.h"
#include "magmap/navcore/trajectory_io.h"

namespace magmap::bench {
namespace {

constexpr double kFloorHeight_m = 4.0;  // Track 3's floors, for the barometer
constexpr double kGridSpacing_m = 1.0;
constexpr double kGridMargin_m = 4.0;

std::string TrialPath(const char* name) {
  return SharedDataDir() + "/real/ipin2023_t3/logfiles/" + name;
}

// The samples of every stream with t in [t0_s, t1_s] (times kept).
SensorLog TimeSlice(const SensorLog& log, double t0_s, double t1_s) {
  SensorLog out = log;
  const auto keep = [&](auto& v) {
    v.erase(std::remove_if(v.begin(), v.end(),
                           [&](const auto& x) { return x.t_s < t0_s || x.t_s > t1_s; }),
            v.end());
  };
  keep(out.acc_mps2);
  keep(out.gyro_radps);
  keep(out.mag_uT);
  keep(out.mag_raw_uT);
  keep(out.mag_bias_uT);
  keep(out.pressure);
  keep(out.gnss);
  keep(out.reference);
  keep(out.orientation);
  return out;
}

// Survey tracks solved into a map with one 1-m grid per floor over their
// windows (what `site create --extent` + `map solve` would be given).
struct SolvedMap {
  SiteMap map;
  MapSolveSummary summary;
  double solve_s = 0.0;
};

SolvedMap SolveFrom(const std::vector<const SensorLog*>& surveys, const LocalEnu& enu,
                    const GeodeticPoint& origin, const Eigen::Vector3d& wmm) {
  TrackOptions to;
  to.floor_heights_m = {{0, 0.0}, {-1, -kFloorHeight_m}, {-2, -2.0 * kFloorHeight_m}};
  std::vector<SurveyTrack> tracks;
  for (const SensorLog* log : surveys) {
    tracks.push_back(BuildSurveyTrack(*log, to, &enu));
    tracks.back().id = static_cast<std::int64_t>(tracks.size());
  }
  std::map<int, Eigen::AlignedBox2d> extent;
  for (const SurveyTrack& t : tracks)
    for (const TrackSample& s : t.samples) extent[s.floor].extend(s.p_en_m);
  std::vector<FloorGridSpec> floors;
  for (const auto& [floor, box] : extent) {
    const Eigen::Vector2d lo = box.min().array() - kGridMargin_m;
    const Eigen::Vector2d hi = box.max().array() + kGridMargin_m;
    floors.push_back({floor, floor * kFloorHeight_m,
                      GridSpec::FromExtent(lo.x(), lo.y(), hi.x(), hi.y(), kGridSpacing_m)});
  }
  SolvedMap out;
  MapSolution sol;
  out.solve_s = TimeSeconds([&] { sol = SolveSurveyMap(tracks, floors, wmm, MapSolverOptions{}); });
  out.map = std::move(sol.map);
  out.map.origin = origin;
  out.summary = sol.summary;
  return out;
}

// A log navigated without the map, with the map for the compass, and with
// the compass and map matching; scored at its POSI after the first.
struct MapRuns {
  AccuracyReport plain, heading, matched;
  double map_served_pct = 0.0;     // compass windows the map corrected
  double updates_weighed_pct = 0.0;  // map-matching updates on the map
  double median_nis = NAN;           // the matcher's consistency (0.69: consistent)
};

MapRuns NavigateWithAndWithout(const SensorLog& log, const SiteMap& map,
                               const GeodeticPoint& origin, const Eigen::Vector3d& wmm,
                               const GeomagneticModel& model) {
  NavigatorOptions nav;
  nav.model = &model;
  nav.use_gnss = false;  // the logs' indoor "GNSS" is the phone's network location
  nav.origin_lat_deg = origin.lat_deg;
  nav.origin_lon_deg = origin.lon_deg;
  nav.origin_height_m = origin.height_m;
  nav.floor_height_m = kFloorHeight_m;
  if (!log.reference.empty() && log.reference.front().has_floor)
    nav.start_floor = log.reference.front().floor;
  const NavResult plain = Navigate(log, nav);
  MapFieldReferenceOptions fo;
  fo.wmm_declination_rad = std::atan2(wmm.x(), wmm.y());
  fo.single_floor_for_all = false;
  const MapFieldReference reference(map, fo);
  NavigatorOptions with_map = nav;
  with_map.field_reference = &reference;
  const NavResult heading = Navigate(log, with_map);
  MapMatcherOptions mo;
  mo.single_floor_for_all = false;
  const MapMatchResult matched = MatchToMap(log, heading, map, with_map, mo);
  MapRuns r;
  r.plain = ScoreAtLaterReferences(plain.points, log);
  r.heading = ScoreAtLaterReferences(heading.points, log);
  r.matched = ScoreAtLaterReferences(matched.points, log);
  std::size_t used = 0, windows = 0;
  for (const TrajectoryPoint& p : heading.points) {
    if (p.compass == CompassDecision::kNone) continue;
    ++windows;
    used += p.map_used ? 1 : 0;
  }
  r.map_served_pct = windows > 0 ? 100.0 * used / windows : 0.0;
  r.median_nis = matched.summary.median_nis;
  r.updates_weighed_pct = matched.summary.updates > 0
                              ? 100.0 * matched.summary.updates_fused / matched.summary.updates
                              : 0.0;
  return r;
}

bool HaveTrials(const std::vector<std::string>& paths) {
  for (const std::string& p : paths) {
    if (!std::ifstream(p).good()) {
      std::fprintf(stderr, "\nskipped: %s not found (../shared/data is missing)\n", p.c_str());
      return false;
    }
  }
  return true;
}

const GeomagneticModel& Model() {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  return model;
}

Eigen::Vector3d WmmAt(const GeodeticPoint& p, const SensorLog& log) {
  return Model()
      .Evaluate(p.lat_deg, p.lon_deg, p.height_m, DecimalYearFromUnix(log.start_unix_s))
      .FieldEnu_uT();
}

// The training loops are walked out and back along the same landmarks: the
// outbound half (up to the turn-around rest) is the survey, the return half
// (from the rest) is navigated with and without its map.
std::vector<Measurement> OutAndBack(const char* file, double survey_end_s, double nav_begin_s) {
  const std::string path = TrialPath(file);
  if (!HaveTrials({path})) return {};
  const SensorLog log = ReadLog(path);
  const SensorLog survey = TimeSlice(log, -1e9, survey_end_s);
  const SensorLog back = TimeSlice(log, nav_begin_s, 1e9);
  const ReferencePoint& o = survey.reference.front();
  const GeodeticPoint origin{o.lat_deg, o.lon_deg, 0.0};
  const Eigen::Vector3d wmm = WmmAt(origin, log);
  const SolvedMap m = SolveFrom({&survey}, LocalEnu(origin), origin, wmm);
  const MapRuns r = NavigateWithAndWithout(back, m.map, origin, wmm, Model());
  return {{"IPIN score without the map", r.plain.ipin_score_m, "m", "", {}},
          {"IPIN score with the map for the compass", r.heading.ipin_score_m, "m", "", {}},
          {"IPIN score with the map, compass + map matching", r.matched.ipin_score_m, "m",
           "report with and without", {}},
          {"mean error at POSI without the map", r.plain.checkpoint_mean_m, "m", "", {}},
          {"mean error at POSI, compass + map matching", r.matched.checkpoint_mean_m, "m", "", {}},
          {"POSI scored", static_cast<double>(back.reference.size() - 1), "", "", {}},
          {"compass windows the map served", r.map_served_pct, "%", "", {}},
          {"map-matching updates on the map", r.updates_weighed_pct, "%", "", {}},
          {"map-matching median normalised innovation squared (0.69: consistent)", r.median_nis, "", "", {}},
          {"map residual RMS before the solve", m.summary.rms_before_uT, "uT", "", {}},
          {"map residual RMS after the solve", m.summary.rms_after_uT, "uT", "", {}}};
}

std::vector<Measurement> BenchTrial01OutAndBack(const BenchContext&) {
  return OutAndBack("IPIN2023_T3_TrainingTrial01_repetition01.txt", 124.0, 160.0);
}
std::vector<Measurement> BenchTrial21OutAndBack(const BenchContext&) {
  return OutAndBack("IPIN2023_T3_TrainingTrial21_repetition01.txt", 90.0, 116.0);
}

// Across logs: the only pair of logs on shared floors. Trial51 walks floor
// 0 about 40 m east of Trial01's loop and touches Trial21's basement only
// at Trial21's first landmark, so the other logs' maps hardly cover it.
std::vector<Measurement> BenchTrial51FromOthers(const BenchContext&) {
  const std::string p01 = TrialPath("IPIN2023_T3_TrainingTrial01_repetition01.txt");
  const std::string p21 = TrialPath("IPIN2023_T3_TrainingTrial21_repetition01.txt");
  const std::string p51 = TrialPath("IPIN2023_T3_TrainingTrial51_repetition02.txt");
  if (!HaveTrials({p01, p21, p51})) return {};
  const SensorLog log01 = ReadLog(p01), log21 = ReadLog(p21), log51 = ReadLog(p51);
  const ReferencePoint& o = log01.reference.front();
  const GeodeticPoint origin{o.lat_deg, o.lon_deg, 0.0};
  const Eigen::Vector3d wmm = WmmAt(origin, log51);
  const SolvedMap m = SolveFrom({&log01, &log21}, LocalEnu(origin), origin, wmm);
  const MapRuns r = NavigateWithAndWithout(log51, m.map, origin, wmm, Model());
  return {{"IPIN score without the map", r.plain.ipin_score_m, "m", "", {}},
          {"IPIN score with the map, compass + map matching", r.matched.ipin_score_m, "m",
           "report with and without", {}},
          {"compass windows the map served", r.map_served_pct, "%", "", {}},
          {"map-matching updates on the map", r.updates_weighed_pct, "%", "", {}}};
}

constexpr char kSection[] = "Map matching (real logs)";
MAGMAP_BENCH_CASE({kSection, "IPIN 2023 T3 Trial01 (floor 0): map out, navigate back",
                   "the outbound half (t <= 124 s, POSI 1-7 as checkpoints with the gyro's DR "
                   "between, Android-calibrated magnetometer) solved into a 1-m map; the return "
                   "half (t >= 160 s) navigated from POSI 8 with no GNSS, scored at POSI 9-14",
                   BenchTrial01OutAndBack});
MAGMAP_BENCH_CASE({kSection, "IPIN 2023 T3 Trial21 (floor -2): map out, navigate back",
                   "as Trial01: survey t <= 90 s (POSI 1-5), navigation t >= 116 s from POSI 6",
                   BenchTrial21OutAndBack});
MAGMAP_BENCH_CASE({kSection, "IPIN 2023 T3 Trial51 with the map of Trial01 + Trial21",
                   "whole logs as surveys; Trial51 (floors 0/-1/-2) from its first POSI, no GNSS; "
                   "its route barely overlaps theirs (see bench_map_ipin.cc)",
                   BenchTrial51FromOthers});

}  // namespace
}  // namespace magmap::bench
