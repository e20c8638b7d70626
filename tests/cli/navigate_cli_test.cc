// `magmap navigate` and `magmap evaluate` through the built binary: a
// synthetic walk written in the project's CSV is navigated, the trajectory
// files are checked, the accuracy is evaluated against the walk's truth,
// and bad input gives exit code 2 with one clear line.
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/navcore/navigator.h"
#include "navcore/synthetic_walk.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

class NavigateCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(::testing::TempDir() + "navcli_" + std::to_string(getpid()));
    std::system(("mkdir -p " + *dir_).c_str());
    const auto model = GeomagneticModel::LoadCof(SourcePath("maps/models/WMM2025.COF"));
    WalkConfig c;
    c.field_enu_uT = model.Evaluate(c.lat0_deg, c.lon0_deg, 0.0, DecimalYearFromUnix(1780000000.0))
                         .FieldEnu_uT();
    c.gnss_sigma_m = 2.0;
    c.gnss_until_s = 100.0;
    WalkTruth truth;
    std::vector<WalkSegment> segs;
    for (double az : {0.0, 90.0, 180.0, 270.0}) segs.push_back({az, 70});
    SensorLog log = SimulateWalk(segs, c, &truth);
    WriteMagmapCsv(log, *dir_ + "/walk.csv");
    std::ofstream t(*dir_ + "/truth.csv");
    t << "t_s,east_m,north_m,heading_deg\n";
    // The walk's truth in the navigator's frame: the origin is the start.
    for (std::size_t i = 0; i < truth.t_s.size(); i += 10)
      t << truth.t_s[i] << "," << truth.east_m[i] << "," << truth.north_m[i] << ","
        << truth.heading_rad[i] * 180.0 / 3.14159265358979 << "\n";
    distance_m_ = truth.distance_m;
  }
  static std::string* dir_;
  static double distance_m_;
};
std::string* NavigateCliTest::dir_ = nullptr;
double NavigateCliTest::distance_m_ = 0.0;

TEST_F(NavigateCliTest, WritesTheTrajectoryCsvWithTheDocumentedHeader) {
  const std::string out = *dir_ + "/traj.csv";
  const RunResult r = RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = Slurp(out);
  const std::string header = csv.substr(0, csv.find('\n'));
  for (const char* col : {"t_s", "lat_deg", "lon_deg", "east_m", "north_m", "up_m", "heading_deg",
                          "sigma_east_m", "sigma_north_m", "sigma_heading_deg", "mode", "step",
                          "compass"})
    EXPECT_NE(header.find(col), std::string::npos) << col;
  EXPECT_NE(csv.find(",gnss,"), std::string::npos);
  EXPECT_NE(csv.find(",dr,"), std::string::npos);  // GNSS stops after 100 s
  // The summary on stderr, and as JSON on stdout.
  EXPECT_NE(r.err.find("navigate:"), std::string::npos);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j.at("steps").get<int>(), 280, 3);
  EXPECT_NEAR(j.at("distance_m").get<double>(), distance_m_, 0.03 * distance_m_);
  EXPECT_GT(j.at("time_dr_s").get<double>(), 50.0);
}

// A 20-s multipath episode (the fixes 20 m north) through the binary: the
// summary counts one jump, the episode's fixes stay rejected and the
// largest error stays that of the walk; with gnss.jump_hold_s 0 (no hold)
// every sixth is forced in and drags the track north.
TEST_F(NavigateCliTest, AGnssJumpIsHeldAndCountedInTheSummary) {
  const auto model = GeomagneticModel::LoadCof(SourcePath("maps/models/WMM2025.COF"));
  WalkConfig c;
  c.field_enu_uT = model.Evaluate(c.lat0_deg, c.lon0_deg, 0.0, DecimalYearFromUnix(1780000000.0))
                       .FieldEnu_uT();
  c.gnss_sigma_m = 2.0;
  std::vector<WalkSegment> segs;
  for (double az : {0.0, 90.0, 180.0, 270.0}) segs.push_back({az, 70});
  WalkTruth truth;
  SensorLog log = SimulateWalk(segs, c, &truth);
  for (GnssFix& f : log.gnss)
    if (f.t_s >= 60.0 && f.t_s < 80.0) f.lat_deg += 20.0 / 111195.0;
  const std::string path = *dir_ + "/multipath.csv";
  WriteMagmapCsv(log, path);
  // The truth over [t0, t1]: the error in that window alone.
  const auto truth_window = [&](const std::string& name, double t0, double t1) {
    const std::string p = *dir_ + "/" + name;
    std::ofstream t(p);
    t << "t_s,east_m,north_m\n";
    for (std::size_t i = 0; i < truth.t_s.size(); i += 10)
      if (truth.t_s[i] >= t0 && truth.t_s[i] <= t1)
        t << truth.t_s[i] << "," << truth.east_m[i] << "," << truth.north_m[i] << "\n";
    return p;
  };
  const std::string before = truth_window("mp_before.csv", 30.0, 60.0);
  const std::string during = truth_window("mp_during.csv", 60.0, 90.0);  // and 10 s after
  const std::string no_hold = *dir_ + "/no_hold.yaml";
  std::ofstream(no_hold) << "gnss:\n  jump_hold_s: 0\n";
  const RunResult held = RunMagmap({"navigate", path, "--out", *dir_ + "/mp1.csv", "--json"});
  const RunResult forced =
      RunMagmap({"navigate", path, "--out", *dir_ + "/mp2.csv", "--json", "--config", no_hold});
  ASSERT_EQ(held.exit_code, 0) << held.err;
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  const auto jh = nlohmann::json::parse(held.out);
  EXPECT_EQ(jh.at("gnss_jumps").get<int>(), 1);
  EXPECT_GE(jh.at("gnss_rejected").get<int>(), 18);
  const auto max_error = [&](const std::string& traj, const std::string& truth_path) {
    const RunResult e = RunMagmap({"evaluate", traj, truth_path, "--json"});
    EXPECT_EQ(e.exit_code, 0) << e.err;
    return nlohmann::json::parse(e.out).at("max_m").get<double>();
  };
  // Held, the episode adds little to the error the walk had before it.
  const double e_before = max_error(*dir_ + "/mp1.csv", before);
  const double e_held = max_error(*dir_ + "/mp1.csv", during), e_forced = max_error(*dir_ + "/mp2.csv", during);
  EXPECT_LT(e_held, e_before + 1.5) << e_before;
  EXPECT_GT(e_forced, 2.0 * e_held) << e_forced << " vs " << e_held;
}

TEST_F(NavigateCliTest, EvaluateReportsTheErrorsAgainstTheTruth) {
  const std::string out = *dir_ + "/traj_eval.csv";
  ASSERT_EQ(RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", out}).exit_code, 0);
  const RunResult r = RunMagmap({"evaluate", out, *dir_ + "/truth.csv", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"mean_m", "rms_m", "p50_m", "p75_m", "p95_m", "max_m", "final_m",
                        "distance_error_pct", "heading_rms_deg", "final_error_pct_of_distance"})
    EXPECT_TRUE(j.contains(k)) << k;
  // Recompute the mean and max error independently from the two files.
  std::vector<std::array<double, 3>> est, tru;
  const auto load = [](const std::string& path, int ce, int cn, std::vector<std::array<double, 3>>* v) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::vector<std::string> c;
      for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
      v->push_back({std::stod(c[0]), std::stod(c[ce]), std::stod(c[cn])});
    }
  };
  load(out, 3, 4, &est);
  load(*dir_ + "/truth.csv", 1, 2, &tru);
  double sum = 0, mx = 0;
  int n = 0;
  std::size_t k = 0;
  for (const auto& q : tru) {
    if (q[0] < est.front()[0] || q[0] > est.back()[0]) continue;
    while (k + 1 < est.size() && est[k + 1][0] < q[0]) ++k;
    const auto& a = est[k];
    const auto& b = est[std::min(k + 1, est.size() - 1)];
    const double w = b[0] > a[0] ? (q[0] - a[0]) / (b[0] - a[0]) : 0.0;
    const double e = std::hypot(a[1] + w * (b[1] - a[1]) - q[1], a[2] + w * (b[2] - a[2]) - q[2]);
    sum += e;
    mx = std::max(mx, e);
    ++n;
  }
  // The CSV rounds positions to a millimetre.
  EXPECT_NEAR(j.at("mean_m").get<double>(), sum / n, 2e-3);
  EXPECT_NEAR(j.at("max_m").get<double>(), mx, 2e-3);
  EXPECT_EQ(j.at("points").get<int>(), n);
  // GNSS for 100 s, then 180 s of compass-aided dead reckoning.
  EXPECT_LT(j.at("max_m").get<double>(), 8.0);
  EXPECT_LT(std::abs(j.at("distance_error_pct").get<double>()), 3.0);
  EXPECT_LT(j.at("heading_rms_deg").get<double>(), 3.0);
  EXPECT_LE(j.at("p50_m").get<double>(), j.at("p95_m").get<double>());
  const RunResult text = RunMagmap({"evaluate", out, *dir_ + "/truth.csv"});
  EXPECT_NE(text.out.find("horizontal error"), std::string::npos);
}

// The written positions spread each step over its duration; --steps-only
// writes the filter's staircase. The step rows are the same in both files;
// between two steps a spread row lies on the way from one step's position
// to the next, on average half a step (0.35 m at 0.7 m steps) ahead of
// the held one (StepInterpolationTest checks it against the truth).
TEST_F(NavigateCliTest, StepsAreSpreadOverTheirDurationUnlessStepsOnly) {
  const std::string spread = *dir_ + "/traj_spread.csv", held = *dir_ + "/traj_held.csv";
  ASSERT_EQ(RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", spread}).exit_code, 0);
  ASSERT_EQ(RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", held, "--steps-only"}).exit_code, 0);
  struct Row {
    double t, e, n;
    bool step;
  };
  const auto load = [](const std::string& path) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    std::vector<Row> rows;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::vector<std::string> c;
      for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
      rows.push_back({std::stod(c[0]), std::stod(c[3]), std::stod(c[4]), c[12] == "1"});
    }
    return rows;
  };
  const std::vector<Row> s = load(spread), h = load(held);
  ASSERT_EQ(s.size(), h.size());
  double ahead_sum = 0.0;
  int between = 0;
  std::size_t prev_step = 0;
  for (std::size_t i = 1; i < h.size(); ++i) {
    if (!h[i].step) continue;
    EXPECT_NEAR(s[i].e, h[i].e, 1e-3);
    EXPECT_NEAR(s[i].n, h[i].n, 1e-3);
    if (prev_step > 0 && h[i].t - h[prev_step].t < 1.5) {
      const double de = h[i].e - h[i - 1].e, dn = h[i].n - h[i - 1].n;
      const double len2 = de * de + dn * dn;
      for (std::size_t j = prev_step + 1; j < i; ++j) {
        // The share of the step the row has moved: within [0, 1].
        const double f = ((s[j].e - h[j].e) * de + (s[j].n - h[j].n) * dn) / std::max(len2, 1e-12);
        EXPECT_GE(f, -1e-3);
        EXPECT_LE(f, 1.0 + 1e-3);
        ahead_sum += std::hypot(s[j].e - h[j].e, s[j].n - h[j].n);
        ++between;
      }
    }
    prev_step = i;
  }
  ASSERT_GT(between, 100);
  EXPECT_NEAR(ahead_sum / between, 0.35, 0.1);
}

// The step model a calibration writes (step_model.linear, as
// `magmap calibrate` stores it) is the one navigate walks with.
TEST_F(NavigateCliTest, TheProfilesCalibratedStepModelIsApplied) {
  const std::string prof = *dir_ + "/step_profile.json";
  std::ofstream(prof) << R"({"format": "magmap-device-profile", "mag_alignment": null,
      "step_model": {"linear": {"a_m": 0.0, "b_m_per_hz": 0.2, "c_m_per_var": null,
                                "slope_observed": true}, "weinberg_k": null}})";
  const auto distance = [&](bool with_profile) {
    std::vector<std::string> args = {"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/step.csv",
                                     "--no-gnss", "--start-lat", "46.5191", "--start-lon", "6.5668",
                                     "--json"};
    if (with_profile) {
      args.push_back("--device");
      args.push_back(prof);
    }
    const RunResult r = RunMagmap(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out).at("distance_m").get<double>();
  };
  // 0.2 m/Hz x 1.8 Hz = 0.36 m per step against the default 0.30 + 0.25 x 1.8 = 0.75 m.
  EXPECT_NEAR(distance(true) / distance(false), 0.36 / 0.75, 0.03);
}

// A profile that calibrates the magnetometer (hard and soft iron) starts
// the compass-bias state at the calibrated prior; one without them (a
// step model only), or none, at the loose one; the config sets either.
TEST_F(NavigateCliTest, TheProfilesMagnetometerCalibrationTightensTheCompassBiasPrior) {
  const std::string mag = *dir_ + "/mag_profile.json";
  std::ofstream(mag) << R"({"format": "magmap-device-profile", "hard_iron_uT": [0, 0, 0],
      "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})";
  const std::string step = *dir_ + "/step_only_profile.json";
  std::ofstream(step) << R"({"format": "magmap-device-profile",
      "step_model": {"linear": {"a_m": 0.3, "b_m_per_hz": 0.25}}})";
  const std::string cfg = *dir_ + "/prior.yaml";
  std::ofstream(cfg) << "init:\n  sigma_compass_bias_calibrated_deg: 2.5\n";
  const auto prior = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/prior.csv",
                                     "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = RunMagmap(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out).at("compass_bias_prior_deg").get<double>();
  };
  constexpr double kTol_deg = 1e-9;  // the options' values, converted twice
  const NavigatorOptions defaults;
  EXPECT_NEAR(prior({}), RadToDeg(defaults.init_sigma_compass_bias_rad), kTol_deg);
  EXPECT_NEAR(prior({"--device", step}), RadToDeg(defaults.init_sigma_compass_bias_rad), kTol_deg);
  EXPECT_NEAR(prior({"--device", mag}), RadToDeg(defaults.init_sigma_compass_bias_calibrated_rad), kTol_deg);
  EXPECT_NEAR(prior({"--device", mag, "--config", cfg}), 2.5, kTol_deg);
  EXPECT_LT(defaults.init_sigma_compass_bias_calibrated_rad, defaults.init_sigma_compass_bias_rad);
}

TEST_F(NavigateCliTest, OtherTrajectoryFormats) {
  for (const char* f : {"geojson", "gpx", "kml"}) {
    const std::string out = *dir_ + "/traj." + f;
    const RunResult r = RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", out, "--format", f});
    ASSERT_EQ(r.exit_code, 0) << f << r.err;
    const std::string s = Slurp(out);
    EXPECT_NE(s.find(std::string(f) == "geojson" ? "LineString" : std::string(f) == "gpx" ? "<trkpt" : "<coordinates>"),
              std::string::npos)
        << f;
  }
}

TEST_F(NavigateCliTest, SmoothAndNoCompassRun) {
  const std::string out = *dir_ + "/traj_s.csv";
  const RunResult r = RunMagmap(
      {"navigate", *dir_ + "/walk.csv", "--out", out, "--smooth", "--no-compass", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.at("smoothed").get<bool>());
  EXPECT_EQ(j.at("compass_fused").get<int>(), 0);
}

// The demo building's navigation route (simulated): after its backward
// stretch and a 1.2-s pause, the first side step is judged on its own half
// and revised by the next step (MotionDirectionClassifier::
// RevisedPrevious); the summary counts the revised classes, and the rows
// carry them: the steps the trajectory marks left are the summary's.
TEST_F(NavigateCliTest, AFirstSideStepAfterAPauseIsRevisedByTheNext) {
  const std::string sim = *dir_ + "/demo_sim";
  RunResult r = RunMagmap({"simulate", "demo-building", "--route", "navigation", "--duration-s",
                           "115", "--no-grid", "--out", sim});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int truth_left = 0, truth_back = 0;
  {
    std::ifstream steps(sim + "/navigation/truth_steps.csv");
    std::string line;
    while (std::getline(steps, line)) {  // t_s,length_m,direction,...
      std::stringstream ss(line);
      std::string field;
      for (int k = 0; k < 3; ++k) std::getline(ss, field, ',');
      truth_left += field == "left";
      truth_back += field == "backward";
    }
  }
  ASSERT_EQ(truth_left, 10);
  ASSERT_EQ(truth_back, 7);
  const std::string out = *dir_ + "/demo_traj.csv";
  r = RunMagmap({"navigate", sim + "/navigation/log.csv", "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j.at("steps_revised").get<int>(), 1);
  EXPECT_GE(j.at("steps_left").get<int>(), 9);
  EXPECT_LE(j.at("steps_left").get<int>(), 10);
  EXPECT_EQ(j.at("steps_backward").get<int>(), 7);
  int rows_left = 0;
  std::ifstream traj(out);
  std::string line;
  while (std::getline(traj, line)) rows_left += line.find(",1,left,") != std::string::npos;
  EXPECT_EQ(rows_left, j.at("steps_left").get<int>());
}

// The shipped config lists every key with its default: applying it in full
// must be accepted and must navigate exactly like the built-in defaults
// (a key that drifted from the code's default would change the result).
TEST_F(NavigateCliTest, TheShippedConfigFileIsTheDefaults) {
  const RunResult plain =
      RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/cfg0.csv", "--json"});
  const RunResult cfg =
      RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/cfg1.csv", "--config",
                 SourcePath("maps/config/navigate.yaml"), "--json"});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(cfg.exit_code, 0) << cfg.err;
  const auto a = nlohmann::json::parse(plain.out), b = nlohmann::json::parse(cfg.out);
  EXPECT_EQ(a.at("steps"), b.at("steps"));
  EXPECT_EQ(a.at("compass_fused"), b.at("compass_fused"));
  EXPECT_EQ(a.at("gnss_fused"), b.at("gnss_fused"));
  // Degrees in the file are rounded: the distance may differ in the last digits.
  EXPECT_NEAR(a.at("distance_m").get<double>(), b.at("distance_m").get<double>(), 0.01);
}

// A profile's magnetometer-to-IMU alignment is applied: a 90-degree
// rotation about the screen normal turns the compass by 90 degrees (the
// walk then starts facing the wrong way), the identity changes nothing,
// and a matrix that is no rotation is refused.
TEST_F(NavigateCliTest, TheProfilesMagnetometerAlignmentIsApplied) {
  const auto run = [&](const std::string& name, const std::string& rows) {
    const std::string prof = *dir_ + "/" + name + ".json";
    std::ofstream(prof) << R"({"mag_alignment": {"r_body_mag": )" << rows << "}}";
    return RunMagmap({"navigate", *dir_ + "/walk.csv", "--device", prof, "--out",
                      *dir_ + "/" + name + ".csv", "--json"});
  };
  const RunResult plain =
      RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/al0.csv", "--json"});
  const RunResult ident = run("al_identity", "[[1,0,0],[0,1,0],[0,0,1]]");
  const RunResult turned = run("al_turned", "[[0,-1,0],[1,0,0],[0,0,1]]");
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(ident.exit_code, 0) << ident.err;
  ASSERT_EQ(turned.exit_code, 0) << turned.err;
  const auto a = nlohmann::json::parse(plain.out), b = nlohmann::json::parse(ident.out),
             c = nlohmann::json::parse(turned.out);
  EXPECT_EQ(a.at("compass_fused"), b.at("compass_fused"));
  EXPECT_EQ(a.at("final_compass_bias_deg"), b.at("final_compass_bias_deg"));
  EXPECT_NE(a.at("final_compass_bias_deg"), c.at("final_compass_bias_deg"));
  const RunResult bad = run("al_bad", "[[2,0,0],[0,1,0],[0,0,1]]");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(CountLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("mag_alignment.r_body_mag"), std::string::npos) << bad.err;
}

// The gyro scale factors a calibration measured are applied: the walk's
// gyro is exact, so a profile that claims z reads 10 % high makes every
// 90-degree turn 8 degrees short (the heading drifts off with the compass
// off), a measured scale of 1 changes nothing, an unmeasured axis is left
// alone, and an absurd scale is refused.
TEST_F(NavigateCliTest, TheProfilesGyroScaleIsApplied) {
  const auto run = [&](const std::string& name, const std::string& gyro) {
    const std::string prof = *dir_ + "/" + name + ".json";
    std::ofstream(prof) << R"({"gyro": )" << gyro << "}";
    return RunMagmap({"navigate", *dir_ + "/walk.csv", "--device", prof, "--no-compass",
                      "--no-gnss-after", "20", "--out", *dir_ + "/" + name + ".csv"});
  };
  const auto heading_rms = [&](const std::string& name) {
    const RunResult e =
        RunMagmap({"evaluate", *dir_ + "/" + name + ".csv", *dir_ + "/truth.csv", "--json"});
    EXPECT_EQ(e.exit_code, 0) << e.err;
    return nlohmann::json::parse(e.out).at("heading_rms_deg").get<double>();
  };
  ASSERT_EQ(run("gs_one", R"({"scale": [1, 1, 1], "scale_measured": [true, true, true]})").exit_code, 0);
  ASSERT_EQ(run("gs_wrong", R"({"scale": [1, 1, 1.1], "scale_measured": [false, false, true]})").exit_code, 0);
  ASSERT_EQ(run("gs_unmeasured", R"({"scale": [1, 1, 1.1], "scale_measured": [false, false, false]})").exit_code, 0);
  const double one = heading_rms("gs_one"), wrong = heading_rms("gs_wrong"),
               unmeasured = heading_rms("gs_unmeasured");
  EXPECT_DOUBLE_EQ(one, unmeasured);
  // Turns short by 8.2, 16.4, 24.5 deg over the last three legs: RMS ~15 deg.
  EXPECT_GT(wrong, one + 5.0) << "one " << one << " wrong " << wrong;
  const RunResult bad = run("gs_bad", R"({"scale": [1, 1, 5], "scale_measured": [true, true, true]})");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(CountLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("gyro.scale"), std::string::npos) << bad.err;
}

TEST_F(NavigateCliTest, BadInputGivesExitCode2AndOneLine) {
  const std::string cfg = *dir_ + "/bad.yaml";
  std::ofstream(cfg) << "compass:\n  sigma_deg: 3\n  no_such_key: 1\n";
  // Values out of their key's range: a negative scale, a fraction above 1.
  const std::string negative = *dir_ + "/negative.yaml";
  std::ofstream(negative) << "gnss:\n  min_sigma_m: 1.5\n  sigma_scale: -0.66\n";
  const std::string fraction = *dir_ + "/fraction.yaml";
  std::ofstream(fraction) << "baro:\n  floor_hysteresis_frac: 1.5\n";
  const std::string hold = *dir_ + "/hold.yaml";
  std::ofstream(hold) << "gnss:\n  jump_max_gap_s: 3\n  jump_hold_s: -30\n";
  const std::string jump_gate = *dir_ + "/jump_gate.yaml";
  std::ofstream(jump_gate) << "gnss:\n  jump_chi2: 0\n";
  const std::string not_profile = *dir_ + "/truth_device.json";
  std::ofstream(not_profile) << R"j({"device": "phone (simulated)", "gyro": {"bias_at_start_radps": [0, 0, 0]},
                                   "mag": {"hard_iron_h_uT": [12, -25, 40]}})j";
  const std::string other_format = *dir_ + "/map_export.json";
  std::ofstream(other_format) << R"({"format": "magmap-map-export", "hard_iron_uT": [0, 0, 0]})";
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"navigate", *dir_ + "/missing.csv", "--out", *dir_ + "/x.csv"}, "missing.csv"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--format", "shp"}, "--format"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--config", cfg},
       cfg + ":3: field 'compass.no_such_key'"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--config", negative},
       negative + ":3: field 'gnss.sigma_scale': must be greater than 0"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--config", fraction},
       fraction + ":2: field 'baro.floor_hysteresis_frac': must lie in 0 to 0.5"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--config", hold},
       hold + ":3: field 'gnss.jump_hold_s': must not be negative"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--config", jump_gate},
       jump_gate + ":2: field 'gnss.jump_chi2': must be greater than 0"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--start-lat", "46"},
       "--start-lon"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--no-gnss-after", "-1"},
       "--no-gnss-after"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--start-azimuth", "1e308"},
       "--start-azimuth"},
      // The output over an input (here the log, spelled another way): refused
      // before anything is read or written.
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/./walk.csv"}, "is also an input"},
      {{"navigate", *dir_ + "/walk.csv", "--out", cfg, "--config", cfg}, "is also an input"},
      {{"evaluate", *dir_ + "/truth.csv", *dir_ + "/nothing.csv"}, "nothing.csv"},
      // A JSON file that is no device profile (the simulator's truth device
      // has a gyro model, but none of a profile's fields) and another format.
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--device", not_profile},
       not_profile + ": not a device profile"},
      {{"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/x.csv", "--device", other_format},
       other_format + ": field 'format': not a device profile"},
  };
  const auto size_of = [](const std::string& p) { return std::filesystem::file_size(p); };
  const auto walk_bytes = size_of(*dir_ + "/walk.csv"), cfg_bytes = size_of(cfg);
  for (const auto& c : cases) {
    const RunResult r = RunMagmap(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.expect << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_EQ(CountLines(r.err.substr(r.err.find("magmap: error"))), 1) << r.err;
  }
  EXPECT_EQ(size_of(*dir_ + "/walk.csv"), walk_bytes);
  EXPECT_EQ(size_of(cfg), cfg_bytes);
  // A failed write (the output path is a folder) leaves no temporary.
  std::filesystem::create_directory(*dir_ + "/folder.csv");
  const RunResult r = RunMagmap({"navigate", *dir_ + "/walk.csv", "--out", *dir_ + "/folder.csv"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(*dir_ + "/folder.csv.tmp"));
}

TEST_F(NavigateCliTest, WithoutAStartPositionItSaysWhatToGive) {
  // A walk without GNSS and without reference points.
  WalkConfig c;
  SensorLog log = SimulateWalk({{0.0, 20}}, c, nullptr);
  const std::string path = *dir_ + "/nostart.csv";
  WriteMagmapCsv(log, path);
  const RunResult r = RunMagmap({"navigate", path, "--out", *dir_ + "/y.csv"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--start-lat"), std::string::npos) << r.err;
  const RunResult ok = RunMagmap({"navigate", path, "--out", *dir_ + "/y.csv", "--start-lat",
                                  "46.5", "--start-lon", "6.6", "--start-azimuth", "0"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

}  // namespace
}  // namespace magmap::test
