// `magmap declination`: the geomagnetic main field at a place and date.
#include <cstdio>
#include <memory>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"

namespace magmap::cli {
namespace {

struct DeclinationArgs {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_m = 0.0;
  std::string date;
  std::string model;
  bool json = false;
};

void RunDeclination(const DeclinationArgs& a) {
  CheckLatLon(a.lat_deg, a.lon_deg);
  CheckHeight(a.height_m, "--height-m");
  const CivilDate date = DateOrToday(a.date);
  const double year = DecimalYear(date);
  const GeomagneticModel model = LoadModel(a.model);
  WarnIfOutsideValidity(model, year);
  const GeomagElements e = model.Evaluate(a.lat_deg, a.lon_deg, a.height_m, year);
  if (a.json) {
    PrintJson({{"lat_deg", a.lat_deg},
               {"lon_deg", a.lon_deg},
               {"height_m", a.height_m},
               {"date", FormatIsoDate(date)},
               {"decimal_year", year},
               {"model", model.name()},
               {"model_valid", model.IsValidAt(year)},
               {"declination_deg", e.declination_deg},
               {"inclination_deg", e.inclination_deg},
               {"intensity_nT", e.total_nT},
               {"horizontal_nT", e.horizontal_nT},
               {"north_nT", e.north_nT},
               {"east_nT", e.east_nT},
               {"down_nT", e.down_nT}});
    return;
  }
  fmt::print("{} at {:.6f}, {:.6f}, {:.1f} m on {} ({:.4f})\n", model.name(), a.lat_deg,
             a.lon_deg, a.height_m, FormatIsoDate(date), year);
  fmt::print("  declination D  {:9.3f} deg (east positive)\n", e.declination_deg);
  fmt::print("  inclination I  {:9.3f} deg (down positive)\n", e.inclination_deg);
  fmt::print("  intensity   F  {:9.1f} nT\n", e.total_nT);
  fmt::print("  horizontal  H  {:9.1f} nT\n", e.horizontal_nT);
  fmt::print("  north       X  {:9.1f} nT\n", e.north_nT);
  fmt::print("  east        Y  {:9.1f} nT\n", e.east_nT);
  fmt::print("  down        Z  {:9.1f} nT\n", e.down_nT);
}

}  // namespace

void AddDeclinationCommand(CLI::App& app) {
  auto args = std::make_shared<DeclinationArgs>();
  CLI::App* cmd = app.add_subcommand(
      "declination", "Geomagnetic field (D, I, F, X, Y, Z) from the WMM at a place and date");
  cmd->add_option("--lat", args->lat_deg, "Latitude, degrees north (WGS84)")->required();
  cmd->add_option("--lon", args->lon_deg, "Longitude, degrees east (WGS84)")->required();
  cmd->add_option("--height-m", args->height_m, "Height above the WGS84 ellipsoid, metres")
      ->capture_default_str();
  cmd->add_option("--date", args->date, "Date YYYY-MM-DD (default: today, UTC)");
  cmd->add_option("--model", args->model,
                  "Geomagnetic model COF file (default: the shipped WMM2025)");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { RunDeclination(*args); });
}

}  // namespace magmap::cli
