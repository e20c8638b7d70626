// `magmap map ...`: list, show, export and delete the map versions of a site
// database.
//
// The export CSV has one row per grid node and floor:
//   floor,east_m,north_m,lat_deg,lon_deg,F_E_uT,F_N_uT,F_U_uT,deviation_deg,
//   sigma_deviation_deg,coverage_m[,other layers...]
// east/north in the site's ENU frame, lat/lon (WGS84) of the node at the
// floor's height through LocalEnu, the field in uT. The deviation is the
// compass error the map models (DESIGN.md, "The physics the map models"):
//   delta = atan2(F_E, F_N) - D_WMM,   degrees, east positive, in (-180, 180]
// with D_WMM the WMM declination at the site origin on the site's date (the
// WMM declination changes by ~0.01 deg per km, far below any map's error, so
// one value serves the site). Without F_E/F_N the map's own deviation layer
// is written. A node without a value (NaN) is an empty cell.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"
#include "solve_report.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {
namespace {

constexpr std::int64_t kLatest = -1;

nlohmann::json ParsedJson(const std::string& text) {
  return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
}

std::int64_t MapBytes(const store::MapRecord& r) {
  std::int64_t b = 0;
  for (const store::MapLayerInfo& l : r.layers) b += l.bytes;
  return b;
}

// ---- map list ---------------------------------------------------------------

struct DbArgs {
  std::string db;
  bool json = false;
};

void RunList(const DbArgs& a) {
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::vector<store::MapRecord> maps = db.ListMaps();
  if (a.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const store::MapRecord& r : maps)
      arr.push_back({{"version", r.version},
                     {"created_utc", r.created_utc},
                     {"label", r.label},
                     {"floors", r.floors.size()},
                     {"layers", r.layers.size()},
                     {"surveys", r.survey_ids},
                     {"bytes", MapBytes(r)}});
    PrintJson(arr);
    return;
  }
  if (maps.empty()) {
    fmt::print("no maps\n");
    return;
  }
  fmt::print("{:>7}  {:<24}  {:>6}  {:>6}  {:>7}  {:>9}  {}\n", "version", "created", "floors",
             "layers", "surveys", "size MB", "label");
  for (const store::MapRecord& r : maps)
    fmt::print("{:>7}  {:<24}  {:>6}  {:>6}  {:>7}  {:>9.2f}  {}\n", r.version, r.created_utc,
               r.floors.size(), r.layers.size(), r.survey_ids.size(), MapBytes(r) / 1e6, r.label);
}

// ---- map show ---------------------------------------------------------------

struct VersionArgs {
  std::string db;
  std::int64_t version = kLatest;
  bool json = false;
};

struct LayerStats {
  double min = NAN, max = NAN, mean = NAN;
  std::size_t nan_count = 0;
};

LayerStats Stats(const std::vector<double>& v) {
  LayerStats s;
  double sum = 0.0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::size_t n = 0;
  for (double x : v) {
    if (std::isnan(x)) {
      ++s.nan_count;
      continue;
    }
    sum += x;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
    ++n;
  }
  if (n > 0) {
    s.min = lo;
    s.max = hi;
    s.mean = sum / static_cast<double>(n);
  }
  return s;
}

void RunShow(const VersionArgs& a) {
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::int64_t version = ResolveMapVersion(db, a.version, "--version");
  const store::MapRecord r = db.GetMap(version);
  const SiteMap map = db.LoadMap(version);
  if (a.json) {
    nlohmann::json floors = nlohmann::json::array();
    for (const FloorMap& f : map.floors) {
      nlohmann::json layers = nlohmann::json::array();
      for (const MapLayer& l : f.layers) {
        const LayerStats st = Stats(l.values);
        layers.push_back({{"name", l.name},
                          {"unit", l.unit},
                          {"dtype", l.precision == LayerPrecision::kFloat32 ? "f4le" : "f8le"},
                          {"nx", f.grid.nx},
                          {"ny", f.grid.ny},
                          {"min", st.min},
                          {"max", st.max},
                          {"mean", st.mean},
                          {"nan_nodes", st.nan_count}});
      }
      floors.push_back({{"floor", f.floor_index},
                        {"height_m", f.height_m},
                        {"origin_east_m", f.grid.origin_east_m},
                        {"origin_north_m", f.grid.origin_north_m},
                        {"spacing_m", f.grid.spacing_m},
                        {"nx", f.grid.nx},
                        {"ny", f.grid.ny},
                        {"layers", layers}});
    }
    PrintJson({{"version", r.version},
               {"created_utc", r.created_utc},
               {"label", r.label},
               {"surveys", r.survey_ids},
               {"solver_settings", ParsedJson(r.solver_settings_json)},
               {"statistics", ParsedJson(r.statistics_json)},
               {"bytes", MapBytes(r)},
               {"floors", floors}});
    return;
  }
  fmt::print("map version {}{}\n", r.version, r.label.empty() ? "" : " '" + r.label + "'");
  fmt::print("created     {}\n", r.created_utc);
  std::string surveys;
  for (std::int64_t id : r.survey_ids) surveys += (surveys.empty() ? "" : ", ") + std::to_string(id);
  fmt::print("surveys     {}\n", surveys.empty() ? "none" : surveys);
  fmt::print("solver      {}\n", r.solver_settings_json);
  // The solve's report as `map solve` printed it; another writer's
  // statistics as they are stored (`--json` gives every field).
  if (const std::optional<MapSolveSummary> report = SolveReportFromText(r.statistics_json)) {
    fmt::print("solve       {} nodes, {} windows ({} samples), {} iterations, {:.2f} s\n", report->nodes,
               report->windows, report->samples, report->iterations, report->total_time_s);
    PrintSolveReport(*report);
  } else {
    fmt::print("statistics  {}\n", r.statistics_json);
  }
  for (const FloorMap& f : map.floors) {
    fmt::print("floor {} (height {:.2f} m): {} x {} nodes at {} m from ({}, {}) m\n",
               f.floor_index, f.height_m, f.grid.nx, f.grid.ny, f.grid.spacing_m,
               f.grid.origin_east_m, f.grid.origin_north_m);
    for (const MapLayer& l : f.layers) {
      const LayerStats st = Stats(l.values);
      fmt::print("  {:<20} {:<4} {}  min {:10.4g}  max {:10.4g}  mean {:10.4g}  empty nodes {}\n",
                 l.name, l.unit, l.precision == LayerPrecision::kFloat32 ? "f4le" : "f8le",
                 st.min, st.max, st.mean, st.nan_count);
    }
  }
}

// ---- map export -------------------------------------------------------------

struct ExportArgs {
  std::string db;
  std::int64_t version = kLatest;
  int floor = std::numeric_limits<int>::min();
  std::string out;
  std::string model;
};

// A value as the shortest text that reads back to the same double; NaN empty.
void AppendValue(std::string* line, double v) {
  line->push_back(',');
  if (!std::isnan(v)) *line += fmt::format("{}", v);
}

void RunExport(const ExportArgs& a) {
  RefuseOutputOverInput(a.out, {a.db, a.model});
  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const std::int64_t version = ResolveMapVersion(db, a.version, "--version");
  store::MapLoadOptions opt;
  if (a.floor != std::numeric_limits<int>::min()) opt.floor_index = a.floor;
  const SiteMap map = db.LoadMap(version, opt);
  const store::SiteInfo site = db.GetSite();

  const GeomagneticModel model = LoadModel(a.model);
  const double year = DecimalYear(site.date);
  WarnIfOutsideValidity(model, year);
  const double decl_rad = model.DeclinationRad(site.origin.lat_deg, site.origin.lon_deg,
                                               site.origin.height_m, year);
  const LocalEnu enu(site.origin);

  // Layers beyond the fixed columns, in the order of the first floor that
  // has them.
  const std::vector<std::string> fixed = {layer::kFieldEast,  layer::kFieldNorth,
                                          layer::kFieldUp,    layer::kDeviation,
                                          layer::kSigmaDeviation, layer::kCoverage};
  std::vector<std::string> extra;
  for (const FloorMap& f : map.floors)
    for (const MapLayer& l : f.layers)
      if (std::find(fixed.begin(), fixed.end(), l.name) == fixed.end() &&
          std::find(extra.begin(), extra.end(), l.name) == extra.end())
        extra.push_back(l.name);

  // Write beside the target and rename at the end: a failed export never
  // leaves a half-written CSV under the requested name.
  const std::string tmp = a.out + ".partial";
  std::FILE* out = std::fopen(tmp.c_str(), "w");
  if (out == nullptr) throw RuntimeError(a.out + ": cannot write the export file");
  std::string header =
      "floor,east_m,north_m,lat_deg,lon_deg,F_E_uT,F_N_uT,F_U_uT,deviation_deg,"
      "sigma_deviation_deg,coverage_m";
  for (const std::string& e : extra) header += "," + e;
  header += "\n";
  bool ok = std::fputs(header.c_str(), out) >= 0;

  const std::size_t total = map.NodeCount();
  std::size_t done = 0, next_report = total / 10;
  std::string line;
  for (const FloorMap& f : map.floors) {
    const auto layer_or_null = [&](const char* name) {
      const MapLayer* l = f.FindLayer(name);
      return l != nullptr ? &l->values : nullptr;
    };
    const std::vector<double>* fe = layer_or_null(layer::kFieldEast);
    const std::vector<double>* fn = layer_or_null(layer::kFieldNorth);
    const std::vector<double>* fu = layer_or_null(layer::kFieldUp);
    const std::vector<double>* dev = layer_or_null(layer::kDeviation);
    const std::vector<double>* sdev = layer_or_null(layer::kSigmaDeviation);
    const std::vector<double>* cov = layer_or_null(layer::kCoverage);
    std::vector<const std::vector<double>*> ex;
    for (const std::string& e : extra) {
      const MapLayer* l = f.FindLayer(e);
      ex.push_back(l != nullptr ? &l->values : nullptr);
    }
    const auto at = [](const std::vector<double>* v, std::size_t k) {
      return v != nullptr ? (*v)[k] : NAN;
    };
    for (std::size_t k = 0; k < f.grid.NodeCount() && ok; ++k) {
      const Eigen::Vector2d p = f.grid.NodePosition(k);
      const GeodeticPoint g = enu.ToGeodetic(Eigen::Vector3d(p.x(), p.y(), f.height_m));
      double deviation_deg = at(dev, k);
      if (fe != nullptr && fn != nullptr) {
        const double e = (*fe)[k], n = (*fn)[k];
        deviation_deg = std::isnan(e) || std::isnan(n)
                            ? NAN
                            : RadToDeg(WrapPi(std::atan2(e, n) - decl_rad));
      }
      line = fmt::format("{},{},{},{:.9f},{:.9f}", f.floor_index, p.x(), p.y(), g.lat_deg,
                         g.lon_deg);
      AppendValue(&line, at(fe, k));
      AppendValue(&line, at(fn, k));
      AppendValue(&line, at(fu, k));
      AppendValue(&line, deviation_deg);
      AppendValue(&line, at(sdev, k));
      AppendValue(&line, at(cov, k));
      for (const std::vector<double>* v : ex) AppendValue(&line, at(v, k));
      line.push_back('\n');
      ok = std::fwrite(line.data(), 1, line.size(), out) == line.size();
      if (++done == next_report && total >= 200000) {
        std::fprintf(stderr, "magmap: exported %zu of %zu nodes\n", done, total);
        next_report += total / 10;
      }
    }
  }
  ok = std::fclose(out) == 0 && ok;
  if (!ok || std::rename(tmp.c_str(), a.out.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw RuntimeError(a.out + ": writing the export failed (disk full?)");
  }
  std::fprintf(stderr, "magmap: map version %lld, %zu nodes written to %s\n",
               static_cast<long long>(version), total, a.out.c_str());
}

// ---- map delete -------------------------------------------------------------

void RunDelete(const VersionArgs& a) {
  store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  db.DeleteMap(a.version);
  if (a.json) {
    PrintJson({{"deleted_version", a.version}});
    return;
  }
  fmt::print("deleted map version {}\n", a.version);
}

}  // namespace

void AddMapCommand(CLI::App& app) {
  CLI::App* map = app.add_subcommand("map", "List, show, export and delete map versions");
  map->require_subcommand(1);

  auto l = std::make_shared<DbArgs>();
  CLI::App* list = map->add_subcommand("list", "List the map versions of a site database");
  list->add_option("DB", l->db, "Site database file")->required();
  list->add_flag("--json", l->json, "Print a JSON array");
  list->callback([l] { RunList(*l); });

  auto s = std::make_shared<VersionArgs>();
  CLI::App* show = map->add_subcommand(
      "show", "Show a map version: solver settings, statistics, layers and their ranges");
  show->add_option("DB", s->db, "Site database file")->required();
  show->add_option("--version", s->version, "Map version (default: the latest)");
  show->add_flag("--json", s->json, "Print one JSON object");
  show->callback([s] { RunShow(*s); });

  auto e = std::make_shared<ExportArgs>();
  CLI::App* exp = map->add_subcommand(
      "export", "Export a map version as CSV, one row per node (deviation against the WMM)");
  exp->add_option("DB", e->db, "Site database file")->required();
  exp->add_option("--version", e->version, "Map version (default: the latest)");
  exp->add_option("--floor", e->floor, "Only this floor (default: all)");
  exp->add_option("--out", e->out, "Output CSV file")->required();
  exp->add_option("--model", e->model,
                  "Geomagnetic model COF file (default: the shipped WMM2025)");
  exp->callback([e] { RunExport(*e); });

  auto d = std::make_shared<VersionArgs>();
  CLI::App* del = map->add_subcommand(
      "delete", "Delete one map version entirely (other versions keep their numbers)");
  del->add_option("DB", d->db, "Site database file")->required();
  del->add_option("--version", d->version, "Map version to delete")->required();
  del->add_flag("--json", d->json, "Print one JSON object");
  del->callback([d] { RunDelete(*d); });
}

}  // namespace magmap::cli
