// `magmap site ...` and `magmap device ...`: create and describe a site
// database (store/site_database.h), check it, list and add its devices.
#include <sys/stat.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"
#include "magmap/calib/device_profile.h"
#include "magmap/navcore/errors.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {
namespace {

// "E0,N0,E1,N1" -> four numbers; InputError naming --extent otherwise.
store::Extent ParseExtent(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != '\0' || !std::isfinite(x))
      throw InputError("", 0, "--extent", "'" + item + "' is not a number (expected E0,N0,E1,N1)");
    v.push_back(x);
  }
  if (v.size() != 4)
    throw InputError("", 0, "--extent", "expected four numbers E0,N0,E1,N1 (metres)");
  return store::Extent{v[0], v[1], v[2], v[3]};
}

double FileSizeMb(const std::string& path) {
  struct stat st {};
  double bytes = 0.0;
  for (const char* suffix : {"", "-wal"})
    if (::stat((path + suffix).c_str(), &st) == 0) bytes += static_cast<double>(st.st_size);
  return bytes / 1e6;
}

nlohmann::json FloorJson(const store::FloorInfo& f) {
  return {{"index", f.index},
          {"name", f.name},
          {"height_m", f.height_m},
          {"extent_m", {f.extent.east0_m, f.extent.north0_m, f.extent.east1_m, f.extent.north1_m}},
          {"spacing_m", f.grid.spacing_m},
          {"nx", f.grid.nx},
          {"ny", f.grid.ny},
          {"nodes", f.grid.NodeCount()}};
}

// ---- site create ----------------------------------------------------------

struct CreateArgs {
  std::string db;
  std::string name;
  double lat_deg = NAN;
  double lon_deg = NAN;
  double height_m = 0.0;
  std::string date;
  std::string extent;
  double spacing_m = NAN;
  int floors = 1;
  double floor_height_m = 3.0;
  std::string notes;
  bool json = false;
};

void RunCreate(const CreateArgs& a) {
  CheckLatLon(a.lat_deg, a.lon_deg);
  CheckHeight(a.height_m, "--height-m");
  if (a.floors < 1 || a.floors > 1000)
    throw InputError("", 0, "--floors", "the number of floors must be within [1, 1000]");
  if (!std::isfinite(a.floor_height_m) || a.floor_height_m <= 0.0)
    throw InputError("", 0, "--floor-height-m", "the floor height must be positive");
  if (!std::isfinite(a.spacing_m) || a.spacing_m <= 0.0)
    throw InputError("", 0, "--spacing-m", "the node spacing must be a positive number");
  store::SiteInfo site;
  site.name = a.name;
  site.origin = GeodeticPoint{a.lat_deg, a.lon_deg, a.height_m};
  site.date = DateOrToday(a.date);
  site.notes = a.notes;
  const store::Extent extent = ParseExtent(a.extent);
  std::vector<store::FloorSpec> floors;
  for (int k = 0; k < a.floors; ++k) {
    store::FloorSpec f;
    f.index = k;
    f.name = k == 0 ? "ground" : "floor " + std::to_string(k);
    f.height_m = k * a.floor_height_m;
    f.extent = extent;
    f.spacing_m = a.spacing_m;
    floors.push_back(f);
  }
  const store::SiteDatabase db = store::SiteDatabase::Create(a.db, site, floors);
  const std::vector<store::FloorInfo> stored = db.ListFloors();
  if (a.json) {
    nlohmann::json fl = nlohmann::json::array();
    for (const store::FloorInfo& f : stored) fl.push_back(FloorJson(f));
    PrintJson({{"db", a.db}, {"name", site.name}, {"schema_version", db.schema_version()},
               {"floors", fl}});
    return;
  }
  const GridSpec& g = stored.front().grid;
  fmt::print("created {}: site '{}', {} floor(s) of {} x {} nodes at {} m\n", a.db, site.name,
             stored.size(), g.nx, g.ny, g.spacing_m);
}

// ---- site show -------------------------------------------------------------

struct DbArgs {
  std::string db;
  bool json = false;
};

void RunShow(const DbArgs& a) {
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const store::SiteInfo s = db.GetSite();
  const std::vector<store::FloorInfo> floors = db.ListFloors();
  const std::size_t devices = db.ListDevices().size();
  const std::vector<store::SurveyRecord> surveys = db.ListSurveys();
  const std::vector<store::MapRecord> maps = db.ListMaps();
  const std::optional<std::int64_t> latest = db.LatestMapVersion();
  if (a.json) {
    nlohmann::json fl = nlohmann::json::array();
    for (const store::FloorInfo& f : floors) fl.push_back(FloorJson(f));
    PrintJson({{"db", a.db},
               {"schema_version", db.schema_version()},
               {"name", s.name},
               {"lat_deg", s.origin.lat_deg},
               {"lon_deg", s.origin.lon_deg},
               {"height_m", s.origin.height_m},
               {"date", FormatIsoDate(s.date)},
               {"notes", s.notes},
               {"created_utc", s.created_utc},
               {"floors", fl},
               {"devices", devices},
               {"surveys", surveys.size()},
               {"maps", maps.size()},
               {"latest_map_version", latest ? nlohmann::json(*latest) : nlohmann::json()},
               {"file_mb", FileSizeMb(a.db)}});
    return;
  }
  fmt::print("site      {}\n", s.name);
  fmt::print("origin    {:.7f} N, {:.7f} E, {:.2f} m (WGS84)\n", s.origin.lat_deg,
             s.origin.lon_deg, s.origin.height_m);
  fmt::print("date      {}\n", FormatIsoDate(s.date));
  if (!s.notes.empty()) fmt::print("notes     {}\n", s.notes);
  fmt::print("created   {}\n", s.created_utc);
  fmt::print("database  {} (schema {}, {:.1f} MB)\n", a.db, db.schema_version(),
             FileSizeMb(a.db));
  fmt::print("floors    {}\n", floors.size());
  for (const store::FloorInfo& f : floors)
    fmt::print("  {:>3}  {:<12} height {:6.2f} m  grid {} x {} nodes at {} m, east {}..{} m, "
               "north {}..{} m\n",
               f.index, f.name, f.height_m, f.grid.nx, f.grid.ny, f.grid.spacing_m,
               f.grid.origin_east_m, f.grid.east_max_m(), f.grid.origin_north_m,
               f.grid.north_max_m());
  fmt::print("devices   {}\nsurveys   {}\nmaps      {}", devices, surveys.size(), maps.size());
  if (latest) fmt::print(" (latest version {})", *latest);
  fmt::print("\n");
}

void RunCheck(const DbArgs& a) {
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::vector<std::string> problems = db.Check();
  if (a.json) {
    PrintJson({{"db", a.db}, {"ok", problems.empty()}, {"problems", problems}});
  } else if (problems.empty()) {
    fmt::print("{}: ok\n", a.db);
  }
  if (!problems.empty()) {
    if (!a.json)
      for (const std::string& p : problems) fmt::print("{}\n", p);
    // One line on stderr: SQLite's report of a page spans several.
    std::string first = problems.front();
    for (std::size_t i = first.find('\n'); i != std::string::npos; i = first.find('\n', i))
      first.replace(i, 1, "; ");
    if (first.size() > 240) first = first.substr(0, 240) + " ...";
    throw InputError(a.db, 0, "",
                     fmt::format("the database file is corrupt: {} problem(s), first: {}",
                                 problems.size(), first));
  }
}

// ---- device list / add ------------------------------------------------------

void RunDeviceList(const DbArgs& a) {
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::vector<store::DeviceRecord> devices = db.ListDevices();
  if (a.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const store::DeviceRecord& d : devices)
      arr.push_back({{"id", d.id},
                     {"name", d.name},
                     {"model", d.model},
                     {"created_utc", d.created_utc},
                     {"profile", nlohmann::json::parse(d.profile_json, nullptr, false)}});
    PrintJson(arr);
    return;
  }
  if (devices.empty()) {
    fmt::print("no devices\n");
    return;
  }
  fmt::print("{:>4}  {:<20} {:<20} {}\n", "id", "name", "model", "created");
  for (const store::DeviceRecord& d : devices)
    fmt::print("{:>4}  {:<20} {:<20} {}\n", d.id, d.name, d.model, d.created_utc);
}

struct DeviceAddArgs {
  std::string db;
  std::string name;
  std::string model;
  std::string profile;
  bool json = false;
};

void RunDeviceAdd(const DeviceAddArgs& a) {
  std::string profile = "{}";
  if (!a.profile.empty()) {
    std::ifstream in(a.profile);
    if (!in) throw RuntimeError(a.profile + ": cannot open the profile file");
    std::stringstream ss;
    ss << in.rdbuf();
    profile = ss.str();
    if (!nlohmann::json::accept(profile))
      throw InputError(a.profile, 0, "", "not valid JSON text");
    // A magmap profile (its "format" key) is checked as `survey import
    // --device FILE` checks it (a singular soft iron had been stored here);
    // other JSON is kept as notes, and `survey import --device NAME`
    // refuses a device whose profile it cannot use.
    const nlohmann::json j = nlohmann::json::parse(profile);
    if (j.is_object() && j.contains("format")) (void)DeviceProfileFromJson(profile, a.profile);
  }
  store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::int64_t id = db.AddDevice({a.name, a.model, profile});
  if (a.json) {
    PrintJson({{"id", id}, {"name", a.name}});
    return;
  }
  fmt::print("added device {} '{}'\n", id, a.name);
}

}  // namespace

void AddSiteCommand(CLI::App& app) {
  CLI::App* site = app.add_subcommand("site", "Create, show and check a site database (SQLite)");
  site->require_subcommand(1);

  auto c = std::make_shared<CreateArgs>();
  CLI::App* create = site->add_subcommand(
      "create", "Create a new site database (refuses to overwrite an existing file)");
  create->add_option("DB", c->db, "Site database file to create")->required();
  create->add_option("--name", c->name, "Site name")->required();
  create->add_option("--lat", c->lat_deg, "Origin latitude, degrees north (WGS84)")->required();
  create->add_option("--lon", c->lon_deg, "Origin longitude, degrees east (WGS84)")->required();
  create->add_option("--height-m", c->height_m, "Origin height above the ellipsoid, metres")
      ->capture_default_str();
  create->add_option("--date", c->date,
                     "Reference date YYYY-MM-DD for the geomagnetic model (default: today)");
  create->add_option("--extent", c->extent,
                     "Grid extent E0,N0,E1,N1 in metres east/north of the origin")
      ->required();
  create->add_option("--spacing-m", c->spacing_m, "Grid node spacing, metres")->required();
  create->add_option("--floors", c->floors, "Number of floors (indices 0..N-1)")
      ->capture_default_str();
  create->add_option("--floor-height-m", c->floor_height_m, "Height between floors, metres")
      ->capture_default_str();
  create->add_option("--notes", c->notes, "Free text stored with the site");
  create->add_flag("--json", c->json, "Print one JSON object");
  create->callback([c] { RunCreate(*c); });

  auto s = std::make_shared<DbArgs>();
  CLI::App* show = site->add_subcommand("show", "Show the site, its floors and grid, counts");
  show->add_option("DB", s->db, "Site database file")->required();
  show->add_flag("--json", s->json, "Print one JSON object");
  show->callback([s] { RunShow(*s); });

  auto k = std::make_shared<DbArgs>();
  CLI::App* check = site->add_subcommand(
      "check", "Verify the file: SQLite integrity and every blob's checksum (exit 2 if corrupt)");
  check->add_option("DB", k->db, "Site database file")->required();
  check->add_flag("--json", k->json, "Print one JSON object");
  check->callback([k] { RunCheck(*k); });
}

void AddDeviceCommand(CLI::App& app) {
  CLI::App* device = app.add_subcommand("device", "Devices of a site and their calibration profiles");
  device->require_subcommand(1);

  auto l = std::make_shared<DbArgs>();
  CLI::App* list = device->add_subcommand("list", "List the devices of a site database");
  list->add_option("DB", l->db, "Site database file")->required();
  list->add_flag("--json", l->json, "Print a JSON array (profiles included)");
  list->callback([l] { RunDeviceList(*l); });

  auto a = std::make_shared<DeviceAddArgs>();
  CLI::App* add = device->add_subcommand("add", "Add a device with a calibration profile");
  add->add_option("DB", a->db, "Site database file")->required();
  add->add_option("--name", a->name, "Device name, unique in the site")->required();
  add->add_option("--model", a->model, "Make and model");
  add->add_option("--profile", a->profile, "Calibration profile, a JSON file (default: {})");
  add->add_flag("--json", a->json, "Print one JSON object");
  add->callback([a] { RunDeviceAdd(*a); });
}

}  // namespace magmap::cli
