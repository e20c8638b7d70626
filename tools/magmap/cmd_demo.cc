// `magmap demo`: the end-to-end story on the shipped demo-building site.
//
// It runs what magmap can do so far and grows with every capability until it
// is the full survey -> map -> navigate -> render story (issue #9). Today:
// the site's geomagnetic reference field and its local frame.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <fmt/core.h>
#include <yaml-cpp/yaml.h>

#include "cli_common.h"
#include "commands.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/geodesy.h"

namespace magmap::cli {
namespace {

struct DemoArgs {
  std::string out_dir = "magmap-demo";
  std::string model;
};

void RunDemo(const DemoArgs& a) {
  const std::string site_path = FindDataFile("demo-building.yaml");
  YAML::Node root;
  try {
    root = YAML::LoadFile(site_path);
  } catch (const YAML::Exception& e) {
    throw InputError(site_path, static_cast<std::size_t>(e.mark.line + 1), "", e.msg);
  }
  const YAML::Node site = root["site"];
  if (!site || !site["origin"])
    throw InputError(site_path, 0, "site.origin", "the scenario has no site origin");
  const double lat = site["origin"]["lat_deg"].as<double>();
  const double lon = site["origin"]["lon_deg"].as<double>();
  const double h = site["origin"]["height_m"].as<double>(0.0);
  const CivilDate date = ParseIsoDate(site["date"].as<std::string>(), "site.date");
  const double year = DecimalYear(date);

  std::filesystem::create_directories(a.out_dir);
  std::fprintf(stderr, "[1/2] site %s: reference field from the geomagnetic model\n",
               site["name"].as<std::string>("demo-building").c_str());
  const GeomagneticModel model = LoadModel(a.model);
  WarnIfOutsideValidity(model, year);
  const GeomagElements e = model.Evaluate(lat, lon, h, year);

  std::fprintf(stderr, "[2/2] local ENU frame at the site origin\n");
  const LocalEnu enu(lat, lon, h);
  const GeodeticPoint corner = enu.ToGeodetic(Eigen::Vector3d(60.0, 40.0, 0.0));

  fmt::print("magmap demo: {} ({:.5f}, {:.5f}, {:.0f} m), {}\n",
             site["name"].as<std::string>("demo-building"), lat, lon, h, FormatIsoDate(date));
  fmt::print("  earth field ({}): D {:.2f} deg, I {:.2f} deg, F {:.0f} nT\n", model.name(),
             e.declination_deg, e.inclination_deg, e.total_nT);
  fmt::print("  field ENU: ({:.2f}, {:.2f}, {:.2f}) uT\n", e.FieldEnu_uT().x(),
             e.FieldEnu_uT().y(), e.FieldEnu_uT().z());
  fmt::print("  site corner (60 m E, 40 m N): {:.7f}, {:.7f}\n", corner.lat_deg, corner.lon_deg);
  fmt::print("  (survey, map solve, navigation and heatmaps join this demo as they land)\n");
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Run the end-to-end demo on the shipped demo-building site");
  cmd->add_option("--out", args->out_dir, "Folder for the demo's files")->capture_default_str();
  cmd->add_option("--model", args->model, "Geomagnetic model COF file (default: WMM2025)");
  cmd->callback([args] { RunDemo(*args); });
}

}  // namespace magmap::cli
