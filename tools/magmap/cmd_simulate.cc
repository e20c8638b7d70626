// `magmap simulate`: runs a scenario (maps/*.yaml) through the simulator and
// writes, per route, the sensor log (project CSV and IPIN layout) and its
// truth, plus the truth field on the site grid (docs/formats.md, "Simulator
// truth files"). Deterministic: the same scenario and --seed give the same
// bytes.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/errors.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/sim_output.h"
#include "magmap/sim/simulator.h"

namespace magmap::cli {
namespace {

struct SimulateArgs {
  std::string scenario;
  std::string out_dir;
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  std::vector<std::string> routes;
  std::string model;
  bool no_grid = false;
  bool json = false;
};

// A path as given, or a shipped scenario by name ("demo-building").
std::string ResolveScenario(const std::string& name) {
  if (std::filesystem::exists(name)) return name;
  if (name.find('/') == std::string::npos) {
    for (const std::string& candidate : {name, name + ".yaml"}) {
      try {
        return FindDataFile(candidate);
      } catch (const RuntimeError&) {
      }
    }
  }
  throw InputError(name, 0, "", "no such scenario file");
}

void RunSimulate(const SimulateArgs& a) {
  if (!(a.duration_s >= 0.0)) throw InputError("", 0, "--duration-s", "must be a number of seconds, not negative");
  const std::string path = ResolveScenario(a.scenario);
  const sim::Scenario sc = sim::LoadScenario(path);
  std::vector<const sim::RouteSpec*> routes;
  for (const sim::RouteSpec& r : sc.routes)
    if (a.routes.empty() || std::find(a.routes.begin(), a.routes.end(), r.name) != a.routes.end())
      routes.push_back(&r);
  for (const std::string& want : a.routes) {
    bool found = false;
    for (const sim::RouteSpec& r : sc.routes) found = found || r.name == want;
    if (!found) throw InputError("", 0, "--route", "the scenario has no route '" + want + "'");
  }

  const GeomagneticModel model = LoadModel(a.model);
  const double year = DecimalYear(sc.site.date);
  WarnIfOutsideValidity(model, year);
  const int steps = static_cast<int>(routes.size()) + (a.no_grid ? 1 : 2);
  int step = 1;
  std::fprintf(stderr, "[%d/%d] %s: magnetic scene\n", step++, steps, sc.site.name.c_str());
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  std::fprintf(stderr, "      %zu dipoles, %zu current segments, earth field %.0f nT (%s)\n",
               scene.dipole_count(), scene.lines().size(), scene.earth().total_nT,
               model.name().c_str());

  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) throw RuntimeError("cannot create " + a.out_dir + ": " + ec.message());

  nlohmann::json summary;
  summary["scenario"] = path;
  summary["site"] = sc.site.name;
  summary["seed"] = a.seed;
  summary["model"] = model.name();
  summary["decimal_year"] = year;
  summary["dipoles"] = scene.dipole_count();
  summary["current_segments"] = scene.lines().size();
  summary["earth_field_enu_uT"] = {scene.earth().f0_enu_uT.x(), scene.earth().f0_enu_uT.y(),
                                   scene.earth().f0_enu_uT.z()};
  summary["declination_deg"] = scene.earth().declination_deg;

  if (!a.no_grid) {
    std::fprintf(stderr, "[%d/%d] truth field on the site grid\n", step++, steps);
    const std::vector<sim::FloorGrid> grids = sim::TruthGrid(sc, scene);
    const std::string dir = (std::filesystem::path(a.out_dir) / "field").string();
    sim::WriteTruthGrid(dir, grids);
    nlohmann::json g = nlohmann::json::array();
    for (const sim::FloorGrid& fg : grids)
      g.push_back({{"floor", fg.floor},
                   {"file", (std::filesystem::path(dir) / fmt::format("floor_{}.csv", fg.floor)).string()},
                   {"nodes", fg.nodes.size()},
                   {"nx", fg.nx},
                   {"ny", fg.ny},
                   {"spacing_m", fg.spacing_m},
                   {"height_m", fg.height_m}});
    summary["grid"] = g;
  }

  summary["routes"] = nlohmann::json::array();
  for (const sim::RouteSpec* r : routes) {
    std::fprintf(stderr, "[%d/%d] route %s\n", step++, steps, r->name.c_str());
    int last_quarter = 0;
    auto progress = [&](double f) {
      const int q = static_cast<int>(f * 4.0);
      if (q > last_quarter && q < 4) {
        std::fprintf(stderr, "      %d%%\n", q * 25);
        last_quarter = q;
      }
    };
    const sim::RouteSimulation rs =
        sim::SimulateScenarioRoute(sc, scene, *r, a.seed, a.duration_s, progress);
    const std::string dir = (std::filesystem::path(a.out_dir) / r->name).string();
    nlohmann::json j = sim::WriteRouteOutput(dir, sc, *r, rs);
    std::fprintf(stderr, "      %.0f s, %zu steps, %zu checkpoints, %zu GNSS fixes -> %s\n",
                 rs.duration_s, rs.steps.size(), rs.checkpoints.size(), rs.log.gnss.size(),
                 dir.c_str());
    summary["routes"].push_back(j);
  }
  {
    const std::string p = (std::filesystem::path(a.out_dir) / "summary.json").string();
    std::FILE* f = std::fopen((p + ".tmp").c_str(), "wb");
    if (!f) throw RuntimeError("cannot write " + p);
    const std::string text = summary.dump(2) + "\n";
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) throw RuntimeError("write failed: " + p);
    std::filesystem::rename(p + ".tmp", p);
  }
  if (a.json) {
    PrintJson(summary);
    return;
  }
  fmt::print("simulated {} ({} routes) into {}\n", sc.site.name, routes.size(), a.out_dir);
  for (const auto& r : summary["routes"])
    fmt::print("  {:<20} {:8.1f} s  {:6} steps  {:4} checkpoints  {:6} GNSS fixes\n",
               r["route"].get<std::string>(), r["duration_s"].get<double>(),
               r["steps"].get<std::size_t>(), r["checkpoints"].get<std::size_t>(),
               r["sensors"]["gnss"]["count"].get<std::size_t>());
}

}  // namespace

void AddSimulateCommand(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate a scenario: sensor logs (CSV and IPIN) and their truth, one folder per route");
  cmd->add_option("scenario", args->scenario,
                  "Scenario YAML file, or the name of a shipped one (e.g. demo-building)")
      ->required();
  cmd->add_option("--out", args->out_dir, "Output folder")->required();
  cmd->add_option("--seed", args->seed, "Run seed (noise, walker, biases)")->capture_default_str();
  cmd->add_option("--duration-s", args->duration_s,
                  "Stop each route after this many seconds (0: the whole route)")
      ->capture_default_str();
  cmd->add_option("--route", args->routes, "Simulate only this route (repeatable)");
  cmd->add_option("--model", args->model, "Geomagnetic model COF file (default: WMM2025)");
  cmd->add_flag("--no-grid", args->no_grid, "Do not write the truth field on the site grid");
  cmd->add_flag("--json", args->json, "Print a JSON summary on stdout");
  cmd->callback([args] { RunSimulate(*args); });
}

}  // namespace magmap::cli
