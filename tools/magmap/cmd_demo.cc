// `magmap demo`: the whole story on the shipped demo-building site, run with
// the real subcommands one after the other, as a user would type them:
//
//   1 simulate   maps/demo-building.yaml: a calibration dance on the lawn,
//                the survey lanes, a separate navigation walk (no GNSS inside)
//   2 calibrate  the phone's magnetometer from the dance -> device.json
//   3 site       a site database at the scenario's origin and grid -> site.db
//   4 survey     the survey walk imported with its reference trajectory
//   5 map solve  the disturbance map (Ceres) stored as map version 1, told
//                of the building's riser (solve.yaml: its plans)
//   6 navigate   the navigation walk three times: without the map, with
//                --site --no-map-match (the map corrects the compass only),
//                and with --site (the map's field also fixes the position)
//   7 evaluate   the trajectories against the simulator's truth
//   8 render     deviation and intensity heatmaps with the three tracks
//
// Each step runs in-process through the same CLI11 application `magmap`
// builds (commands.h), its stdout/stderr captured under OUT/logs/, its
// `--json` result read back for the table. The demo prints the accuracy
// table on stdout and writes it to OUT/demo.json. It takes about 15 s
// (most of it the map solve), so CI runs it whole.
//
// The output folder is cleared only when it holds a previous demo (its
// demo.json marker); any other non-empty folder is refused, so the demo
// never deletes a user's files.
#include <unistd.h>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/time.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMarker = "demo.json";

struct DemoArgs {
  std::string out_dir = "magmap-demo";
  std::string model;
  bool json = false;
};

// Points file descriptor `fd` at `path` until destroyed (then restores it).
class Redirect {
 public:
  Redirect(int fd, const std::string& path) : fd_(fd) {
    std::fflush(stdout);
    std::fflush(stderr);
    saved_ = ::dup(fd);
    const int f = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (saved_ < 0 || f < 0) {
      if (saved_ >= 0) ::close(saved_);
      if (f >= 0) ::close(f);
      saved_ = -1;
      throw RuntimeError("cannot write the demo log " + path);
    }
    ::dup2(f, fd);
    ::close(f);
  }
  ~Redirect() {
    std::cout.flush();
    std::fflush(stdout);
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, fd_);
      ::close(saved_);
    }
  }
  Redirect(const Redirect&) = delete;
  Redirect& operator=(const Redirect&) = delete;

 private:
  int fd_;
  int saved_ = -1;
};

class Demo {
 public:
  Demo(const DemoArgs& a, int steps) : a_(a), steps_(steps) {}

  // Runs `magmap ARGS...` in-process; stdout goes to logs/NAME.out, stderr to
  // logs/NAME.log. Returns the stdout text. A failing step names its log.
  std::string Run(const std::string& name, const std::string& what,
                  const std::vector<std::string>& args) {
    ++step_;
    std::fprintf(stderr, "[%d/%d] %s ...", step_, steps_, what.c_str());
    std::fflush(stderr);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string out_path = (fs::path(a_.out_dir) / "logs" / (name + ".out")).string();
    const std::string log_path = (fs::path(a_.out_dir) / "logs" / (name + ".log")).string();
    std::string failure;
    bool input_error = false;
    {
      CLI::App app{"magmap", "magmap"};
      app.require_subcommand(1);
      AddAllCommands(app);
      std::vector<std::string> argv_s = {"magmap"};
      argv_s.insert(argv_s.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (std::string& s : argv_s) argv.push_back(s.data());
      Redirect out(STDOUT_FILENO, out_path);
      Redirect err(STDERR_FILENO, log_path);
      std::fprintf(stderr, "magmap");
      for (const std::string& s : args) std::fprintf(stderr, " %s", s.c_str());
      std::fprintf(stderr, "\n");
      try {
        app.parse(static_cast<int>(argv.size()), argv.data());
      } catch (const CLI::ParseError& e) {
        failure = e.what();
      } catch (const InputError& e) {
        failure = e.what();
        input_error = true;
      } catch (const std::exception& e) {
        failure = e.what();
      }
      if (!failure.empty()) std::fprintf(stderr, "magmap: error: %s\n", failure.c_str());
    }
    const double dt =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!failure.empty()) {
      std::fprintf(stderr, " failed\n");
      const std::string msg = "demo step '" + name + "' failed: " + failure + " (log: " +
                              log_path + ")";
      if (input_error) throw InputError("", 0, "", msg);
      throw RuntimeError(msg);
    }
    std::fprintf(stderr, " %.1f s\n", dt);
    times_[name] = dt;
    std::ifstream in(out_path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  nlohmann::json RunJson(const std::string& name, const std::string& what,
                         std::vector<std::string> args) {
    args.push_back("--json");
    const std::string text = Run(name, what, args);
    nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded())
      throw RuntimeError("demo step '" + name + "' did not print JSON (see " + a_.out_dir +
                         "/logs/" + name + ".out)");
    return j;
  }

  const nlohmann::json& times() const { return times_; }

 private:
  const DemoArgs& a_;
  int steps_;
  int step_ = 0;
  nlohmann::json times_ = nlohmann::json::object();
};

nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) throw RuntimeError("cannot read " + path);
  return j;
}

// Prepares the output folder: created, or cleared when it holds a previous
// demo; refused when it holds anything else.
void PrepareOutDir(const std::string& dir) {
  const fs::path p(dir);
  if (fs::exists(p)) {
    if (!fs::is_directory(p)) throw InputError(dir, 0, "--out", "exists and is not a folder");
    const bool empty = fs::is_empty(p);
    if (!empty && !fs::exists(p / kMarker))
      throw InputError(dir, 0, "--out",
                       "the folder is not empty and holds no previous demo (demo.json); "
                       "choose another --out");
    if (!empty) {
      for (const char* name : {"sim", "logs", "site.db", "site.db-wal", "site.db-shm",
                               "device.json", "solve.yaml", "nav_without_map.csv", "nav_with_map.csv", "nav_map_match.csv",
                               "deviation.png", "deviation.pgw", "deviation.wgs84.pgw",
                               "intensity.png", "intensity.pgw", "intensity.wgs84.pgw", kMarker})
        fs::remove_all(p / name);
    }
  }
  fs::create_directories(p / "logs");
  // The marker first: a demo stopped half-way is still recognised as one.
  std::ofstream(p / kMarker) << "{\"status\": \"running\"}\n";
}

double Frobenius(const nlohmann::json& a, const nlohmann::json& b, double* norm_b) {
  double d = 0.0, n = 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const double x = a[r][c].get<double>(), y = b[r][c].get<double>();
      d += (x - y) * (x - y);
      n += y * y;
    }
  *norm_b = std::sqrt(n);
  return std::sqrt(d);
}

void RunDemo(const DemoArgs& a) {
  const std::string scenario_path = FindDataFile("demo-building.yaml");
  const sim::Scenario scenario = sim::LoadScenario(scenario_path);
  const sim::SiteSpec& site = scenario.site;
  PrepareOutDir(a.out_dir);
  const fs::path out(a.out_dir);
  const auto path = [&](const std::string& rel) { return (out / rel).string(); };
  const auto num = [](double v) { return fmt::format("{:.9g}", v); };

  Demo demo(a, 13);
  std::vector<std::string> model_args;
  if (!a.model.empty()) model_args = {"--model", a.model};
  const auto with_model = [&](std::vector<std::string> v) {
    v.insert(v.end(), model_args.begin(), model_args.end());
    return v;
  };

  // 1. The data: three routes of the same phone.
  const nlohmann::json sim_summary = demo.RunJson(
      "simulate", "simulating demo-building (calibration, survey, navigation)",
      with_model({"simulate", scenario_path, "--out", path("sim"), "--no-grid"}));

  // 2. Device calibration from the dance.
  const std::string date = FormatIsoDate(site.date);
  std::vector<std::string> cal_args = {"calibrate", path("sim/calibration/log.csv"),
                                       "--lat", num(site.origin.lat_deg), "--lon",
                                       num(site.origin.lon_deg), "--height-m",
                                       num(site.origin.height_m), "--date", date, "--out",
                                       path("device.json")};
  if (!a.model.empty()) cal_args.insert(cal_args.end(), {"--geomag-model", a.model});
  const nlohmann::json cal = demo.RunJson(
      "calibrate", "calibrating the phone's magnetometer from the dance", cal_args);
  const nlohmann::json truth_dev = ReadJsonFile(path("sim/calibration/truth_device.json"));

  // 3. The site database on the scenario's grid.
  const double spacing = site.grid.spacing_m;
  const std::string extent = fmt::format("{},{},{},{}", site.grid.min_m.x(), site.grid.min_m.y(),
                                         site.grid.max_m.x(), site.grid.max_m.y());
  demo.RunJson("site", "creating the site database",
               {"site", "create", path("site.db"), "--name", site.name, "--lat",
                num(site.origin.lat_deg), "--lon", num(site.origin.lon_deg), "--height-m",
                num(site.origin.height_m), "--date", date, "--extent=" + extent, "--spacing-m",
                num(spacing)});

  // 4-5. Survey and map.
  const nlohmann::json imp = demo.RunJson(
      "survey-import", "importing the survey walk",
      {"survey", "import", path("site.db"), path("sim/survey/log.csv"), "--device",
       path("device.json"), "--floor", "0", "--reference",
       path("sim/survey/truth_trajectory.csv"), "--name", "survey lanes"});
  // The building's risers from its plans (the scenario's DC conductors
  // through the survey height): without them the solve spreads a riser's
  // circulation over the cells between the lanes (MapSolverOptions::
  // vertical_currents).
  // (The survey is imported on floor 0, the site's first.)
  std::vector<std::string> solve_args = {"map", "solve", path("site.db"), "--label", "demo"};
  const std::vector<Eigen::Vector2d> risers =
      sim::RisersOnFloor(scenario, site.floors.front().height_m);
  if (!risers.empty()) {
    std::string yaml = "# The building's risers (from its plans) for the map solve.\nvertical_currents:\n";
    for (const Eigen::Vector2d& r : risers)
      yaml += fmt::format("  - {{floor: 0, east_m: {}, north_m: {}}}\n", r.x(), r.y());
    std::ofstream f(path("solve.yaml"));
    f << yaml;
    if (!f.flush()) throw RuntimeError("cannot write " + path("solve.yaml"));
    solve_args.insert(solve_args.end(), {"--config", path("solve.yaml")});
  }
  const nlohmann::json solve = demo.RunJson("map-solve", "solving the disturbance map",
                                            with_model(solve_args));

  // 6-7. Navigation without and with the map, evaluated against the truth.
  const std::string nav_log = path("sim/navigation/log.csv");
  const std::string truth = path("sim/navigation/truth_trajectory.csv");
  const nlohmann::json nav0 = demo.RunJson(
      "navigate-without-map", "navigating the walk without the map",
      with_model({"navigate", nav_log, "--device", path("device.json"), "--out",
                  path("nav_without_map.csv")}));
  const nlohmann::json nav1 = demo.RunJson(
      "navigate-with-map", "navigating the walk with the map for the compass only",
      with_model({"navigate", nav_log, "--device", path("device.json"), "--site",
                  path("site.db"), "--no-map-match", "--out", path("nav_with_map.csv")}));
  const nlohmann::json nav2 = demo.RunJson(
      "navigate-map-match", "navigating the walk with the map (compass and map matching)",
      with_model({"navigate", nav_log, "--device", path("device.json"), "--site",
                  path("site.db"), "--out", path("nav_map_match.csv")}));
  const nlohmann::json ev0 = demo.RunJson(
      "evaluate-without-map", "evaluating the trajectory without the map",
      {"evaluate", path("nav_without_map.csv"), truth});
  const nlohmann::json ev1 =
      demo.RunJson("evaluate-with-map", "evaluating the trajectory with the map",
                   {"evaluate", path("nav_with_map.csv"), truth});
  const nlohmann::json ev2 =
      demo.RunJson("evaluate-map-match", "evaluating the map-matched trajectory",
                   {"evaluate", path("nav_map_match.csv"), truth});

  // 8. Pictures.
  for (const char* layer : {"deviation", "intensity"})
    demo.RunJson(std::string("render-") + layer, std::string("rendering the ") + layer + " map",
                 {"render", path("site.db"), "--layer", layer, "--tracks", truth,
                  path("nav_without_map.csv"), path("nav_with_map.csv"),
                  path("nav_map_match.csv"), "--size", "1600x1150",
                  "--out", path(std::string(layer) + ".png")});

  // The table.
  double s_norm = 1.0;
  const Eigen::Vector3d h_est(cal["hard_iron_uT"][0].get<double>(),
                              cal["hard_iron_uT"][1].get<double>(),
                              cal["hard_iron_uT"][2].get<double>());
  const nlohmann::json& tm = truth_dev["mag"];
  const Eigen::Vector3d h_true(tm["hard_iron_h_uT"][0].get<double>(),
                               tm["hard_iron_h_uT"][1].get<double>(),
                               tm["hard_iron_h_uT"][2].get<double>());
  const double s_err = Frobenius(cal["soft_iron"], tm["soft_iron_S"], &s_norm);
  // Gyro scale: the worst measured axis against the simulated matrix' diagonal.
  double gyro_scale_err_pct = NAN;
  for (int axis = 0; axis < 3; ++axis) {
    if (!cal["gyro"]["scale_measured"][axis].get<bool>()) continue;
    const double e = 100.0 * std::fabs(cal["gyro"]["scale"][axis].get<double>() -
                                       truth_dev["gyro"]["matrix_M"][axis][axis].get<double>());
    gyro_scale_err_pct = std::isfinite(gyro_scale_err_pct) ? std::max(gyro_scale_err_pct, e) : e;
  }
  const double distance = ev0["truth_distance_m"].get<double>();
  const auto ratio = [](double x, double y) { return y > 0.0 ? x / y : NAN; };

  nlohmann::json report = {
      {"site", {{"name", site.name},
                {"lat_deg", site.origin.lat_deg},
                {"lon_deg", site.origin.lon_deg},
                {"date", date},
                {"grid_spacing_m", spacing}}},
      {"calibration",
       {{"hard_iron_error_uT", (h_est - h_true).norm()},
        {"soft_iron_error_pct", 100.0 * s_err / s_norm},
        {"gyro_scale_error_pct", gyro_scale_err_pct},
        {"residual_rms_uT", cal["residual_rms_uT"]},
        {"passed", cal["passed"]}}},
      {"survey", {{"windows", imp["windows"]}, {"mag_samples", imp["mag_samples"]},
                  {"duration_s", imp["duration_s"]}}},
      {"map", {{"version", solve["version"]},
               {"nodes", solve.value("nodes", nlohmann::json())},
               {"rms_after_uT", solve.value("rms_after_uT", nlohmann::json())}}},
      {"navigation",
       {{"distance_m", distance},
        {"without_map", {{"mean_m", ev0["mean_m"]}, {"max_m", ev0["max_m"]},
                         {"final_m", ev0["final_m"]},
                         {"mean_pct_of_distance", ev0["mean_error_pct_of_distance"]},
                         {"heading_rms_deg", ev0["heading_rms_deg"]},
                         {"compass_rejected_share", nav0["compass_rejected_share"]}}},
        {"with_map", {{"mean_m", ev1["mean_m"]}, {"max_m", ev1["max_m"]},
                      {"final_m", ev1["final_m"]},
                      {"mean_pct_of_distance", ev1["mean_error_pct_of_distance"]},
                      {"heading_rms_deg", ev1["heading_rms_deg"]},
                      {"compass_rejected_share", nav1["compass_rejected_share"]},
                      {"map_used_share", nav1["site"]["map_used_share"]}}},
        {"map_match", {{"mean_m", ev2["mean_m"]}, {"max_m", ev2["max_m"]},
                       {"final_m", ev2["final_m"]},
                       {"mean_pct_of_distance", ev2["mean_error_pct_of_distance"]},
                       {"heading_rms_deg", ev2["heading_rms_deg"]},
                       {"compass_rejected_share", nav2["compass_rejected_share"]},
                       {"map_used_share", nav2["site"]["map_used_share"]},
                       {"mean_correction_m", nav2["map_match"]["mean_correction_m"]}}},
        {"mean_error_ratio",
         ratio(ev0["mean_m"].get<double>(), ev1["mean_m"].get<double>())},
        {"mean_error_ratio_map_match",
         ratio(ev0["mean_m"].get<double>(), ev2["mean_m"].get<double>())}}},
      {"step_times_s", demo.times()},
      {"files",
       {{"site_db", path("site.db")}, {"device_profile", path("device.json")},
        {"trajectories",
         {path("nav_without_map.csv"), path("nav_with_map.csv"), path("nav_map_match.csv")}},
        {"images", {path("deviation.png"), path("intensity.png")}},
        {"logs", path("logs")}}}};
  {
    std::ofstream f(path(kMarker));
    f << report.dump(2) << "\n";
  }
  if (a.json) {
    PrintJson(report);
    return;
  }
  (void)sim_summary;
  fmt::print("magmap demo: {} ({:.5f}, {:.5f}), {}\n", site.name, site.origin.lat_deg,
             site.origin.lon_deg, date);
  fmt::print("  calibration  hard iron error {:.2f} uT, soft iron error {:.2f} %, residual "
             "{:.2f} uT, gyro scale error {:.2f} % (truth: the simulator's)\n",
             (h_est - h_true).norm(), 100.0 * s_err / s_norm,
             cal["residual_rms_uT"].get<double>(), gyro_scale_err_pct);
  fmt::print("  survey       {:.0f} s walk, {} magnetometer windows\n",
             imp["duration_s"].get<double>(), imp["windows"].get<long long>());
  fmt::print("  map          version {}, grid {:.1f} m, residual {:.2f} uT per axis\n",
             solve["version"].get<long long>(), spacing,
             solve.value("rms_after_uT", NAN));
  fmt::print("  navigation   {:.1f} m indoors, no GNSS, start at the first checkpoint\n\n",
             distance);
  fmt::print("  {:<28} {:>12} {:>12} {:>12}\n", "", "without map", "map heading",
             "+ matching");
  const auto row = [&](const char* label, const char* key) {
    fmt::print("  {:<28} {:>12.2f} {:>12.2f} {:>12.2f}\n", label, ev0[key].get<double>(),
               ev1[key].get<double>(), ev2[key].get<double>());
  };
  row("mean position error [m]", "mean_m");
  row("max position error [m]", "max_m");
  row("final position error [m]", "final_m");
  row("mean error [% of distance]", "mean_error_pct_of_distance");
  row("heading RMS [deg]", "heading_rms_deg");
  fmt::print("  {:<28} {:>12.1f} {:>12.1f} {:>12.1f}\n", "compass rejected [%]",
             100.0 * nav0["compass_rejected_share"].get<double>(),
             100.0 * nav1["compass_rejected_share"].get<double>(),
             100.0 * nav2["compass_rejected_share"].get<double>());
  fmt::print("  {:<28} {:>12} {:>12.1f} {:>12.1f}\n", "map used [% of compass]", "-",
             100.0 * nav1["site"]["map_used_share"].get<double>(),
             100.0 * nav2["site"]["map_used_share"].get<double>());
  fmt::print("\n  mean position error without the map / with it: {:.2f}x (heading), {:.2f}x "
             "(heading + matching)\n",
             ratio(ev0["mean_m"].get<double>(), ev1["mean_m"].get<double>()),
             ratio(ev0["mean_m"].get<double>(), ev2["mean_m"].get<double>()));
  fmt::print("  files in {}: site.db, device.json, {}nav_*.csv, deviation.png, intensity.png, "
             "logs/ (each step's output)\n",
             a.out_dir, fs::exists(out / "solve.yaml") ? "solve.yaml, " : "");
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "Run the end-to-end demo on the shipped demo-building site: simulate, calibrate, survey, "
      "solve the map, navigate with and without it, render, and print the accuracy table");
  cmd->add_option("--out", args->out_dir,
                  "Folder for the demo's files (a previous demo there is replaced)")
      ->capture_default_str();
  cmd->add_option("--model", args->model, "Geomagnetic model COF file (default: WMM2025)");
  cmd->add_flag("--json", args->json, "Print the accuracy table as one JSON object");
  cmd->callback([args] { RunDemo(*args); });
}

}  // namespace magmap::cli
