// `magmap render`: one layer of one floor of a site's map as a heatmap PNG
// with its world files (mapper/heatmap.h), optionally with tracks drawn
// over it.
//
// Tracks are read with ReadTrackCsv (magmap trajectory CSVs, the
// simulator's truth trajectories, any CSV with east_m/north_m or
// lat_deg/lon_deg); lat/lon are converted to the site's ENU frame through
// its origin and, when a track has both, are the ones used (its east/north
// may be another frame's) unless they lie more than 100 km from the site
// (a walk navigated without a geographic anchor is written around 0, 0
// deg). A track with a floor column shows only its points on the rendered
// floor (the others break the line).
//
// The vertical currents the solve was told of (`map solve --config`,
// vertical_currents) are marked where they pierce the rendered floor, with
// the current the map holds (its statistics), unless --no-currents.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <tuple>

#include <fmt/core.h>

#include "cli_common.h"
#include "commands.h"
#include "solve_report.h"
#include "magmap/mapper/heatmap.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/trajectory_io.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {
namespace {

// Lat/lon of a track point this far from the site origin are not the
// site's (see the header comment): its east/north are drawn instead.
constexpr double kTrackLatLonReach_m = 100e3;

constexpr std::int64_t kLatest = -1;
constexpr int kNoFloor = std::numeric_limits<int>::min();

struct RenderArgs {
  std::string db;
  std::string layer;
  std::int64_t version = kLatest;
  int floor = kNoFloor;
  std::vector<std::string> tracks;
  bool arrows = false;
  bool no_currents = false;
  std::string size = "1600x1200";
  std::string range;
  double clip_percentile = 98.0;
  int png_level = kPngFast;
  std::string out;
  bool json = false;
};

// "WxH" in pixels.
std::pair<int, int> ParseSize(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
    throw InputError("", 0, "--size", "expected WIDTHxHEIGHT in pixels (e.g. 2000x1500), got '" +
                                          text + "'");
  return {w, h};
}

// "LO,HI" in the layer's unit.
std::pair<double, double> ParseRange(const std::string& text) {
  double lo = 0.0, hi = 0.0;
  char comma = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%lf%c%lf%c", &lo, &comma, &hi, &extra) != 3 || comma != ',')
    throw InputError("", 0, "--range", "expected LO,HI (e.g. -20,20), got '" + text + "'");
  return {lo, hi};
}

std::string FloorList(const store::MapRecord& r) {
  std::string s;
  for (const FloorMap& f : r.floors) s += (s.empty() ? "" : ", ") + std::to_string(f.floor_index);
  return s;
}

int ChooseFloor(const store::MapRecord& r, int requested, const std::string& db_path) {
  if (r.floors.empty())
    throw InputError(db_path, 0, "--version", "map version " + std::to_string(r.version) +
                                                  " has no floors");
  if (requested == kNoFloor) {
    for (const FloorMap& f : r.floors)
      if (f.floor_index == 0) return 0;
    return r.floors.front().floor_index;
  }
  for (const FloorMap& f : r.floors)
    if (f.floor_index == requested) return requested;
  throw InputError(db_path, 0, "--floor",
                   "map version " + std::to_string(r.version) + " has no floor " +
                       std::to_string(requested) + " (floors: " + FloorList(r) + ")");
}

void CheckLayer(const store::MapRecord& r, int floor, const std::string& name,
                const std::string& option, const std::string& db_path) {
  std::string have;
  for (const store::MapLayerInfo& l : r.layers) {
    if (l.floor_index != floor) continue;
    if (l.name == name) return;
    have += (have.empty() ? "" : ", ") + l.name;
  }
  throw InputError(db_path, 0, option,
                   "map version " + std::to_string(r.version) + " has no layer '" + name +
                       "' on floor " + std::to_string(floor) +
                       " (layers: " + (have.empty() ? "none" : have) + ")");
}

// The tracks in the site's ENU frame, labelled by file stem, with the parent
// folder when the stem does not tell the tracks apart: two tracks share it,
// or it is a simulator truth file (DIR/<route>/truth_trajectory.csv).
std::vector<HeatmapTrack> LoadTracks(const std::vector<std::string>& paths, const LocalEnu& enu,
                                     int floor) {
  std::map<std::string, int> stem_count;
  for (const std::string& p : paths) ++stem_count[std::filesystem::path(p).stem().string()];
  std::vector<HeatmapTrack> tracks;
  for (const std::string& p : paths) {
    const Track t = ReadTrackCsv(p);
    HeatmapTrack ht;
    const std::filesystem::path fp(p);
    ht.label = fp.stem().string();
    const bool generic = ht.label.rfind("truth_", 0) == 0;
    if ((stem_count[ht.label] > 1 || generic) && fp.has_parent_path())
      ht.label = fp.parent_path().filename().string() + "/" + ht.label;
    const Eigen::Vector2d gap = Eigen::Vector2d::Constant(NAN);
    for (const TrackPoint& q : t.points) {
      if (q.has_floor && q.floor != floor) {
        ht.points_en_m.push_back(gap);
        continue;
      }
      // Lat/lon first: a track's east/north may be in another frame than
      // the site's (`navigate` without --site writes them from its start).
      // But not lat/lon far from the site: a walk with no geographic anchor
      // (no GNSS, a start known only in local metres) is written around
      // (0, 0) deg, and its east/north are then the ones that mean something.
      Eigen::Vector3d p_enu_m = Eigen::Vector3d::Constant(NAN);
      if (q.has_latlon)
        p_enu_m = enu.ToEnu(q.lat_deg, q.lon_deg, enu.origin().height_m);
      if (q.has_latlon && (!q.has_en || p_enu_m.head<2>().norm() <= kTrackLatLonReach_m)) {
        ht.points_en_m.emplace_back(p_enu_m.x(), p_enu_m.y());
      } else if (q.has_en) {
        ht.points_en_m.emplace_back(q.east_m, q.north_m);
      }
    }
    tracks.push_back(std::move(ht));
  }
  return tracks;
}

std::string FormatLatLon(const GeodeticPoint& p) {
  return fmt::format("{:.5f} {}, {:.5f} {}", std::fabs(p.lat_deg), p.lat_deg < 0 ? "S" : "N",
                     std::fabs(p.lon_deg), p.lon_deg < 0 ? "W" : "E");
}

void RunRender(const RenderArgs& a) {
  {
    // The PNG and its world files beside it.
    std::vector<std::string> inputs = a.tracks;
    inputs.push_back(a.db);
    const std::string stem = a.out.size() > 4 ? a.out.substr(0, a.out.size() - 4) : a.out;
    for (const std::string& out : {a.out, stem + ".pgw", stem + ".wgs84.pgw"}) RefuseOutputOverInput(out, inputs);
  }
  const HeatmapLayer which = ParseHeatmapLayer(a.layer, "--layer");
  const HeatmapLayerInfo& info = GetHeatmapLayerInfo(which);
  HeatmapOptions opt;
  std::tie(opt.width_px, opt.height_px) = ParseSize(a.size);
  if (!a.range.empty()) opt.range = ParseRange(a.range);
  opt.clip_percentile = a.clip_percentile;
  opt.draw_arrows = a.arrows;
  opt.Validate();
  if (a.png_level != kPngFast && (a.png_level < 0 || a.png_level > 9))
    throw InputError("", 0, "--png-level", "the PNG level must be 0 (none) to 9 (smallest)");
  {
    // Refuse a bad output name before reading anything.
    const std::string ext = ".png";
    if (a.out.size() <= ext.size() || a.out.compare(a.out.size() - ext.size(), ext.size(), ext) != 0)
      throw InputError("", 0, "--out", "the output file must end in .png: '" + a.out + "'");
  }

  const store::SiteDatabase db = store::SiteDatabase::Open(a.db);
  const store::SiteInfo site = db.GetSite();
  const std::int64_t version = ResolveMapVersion(db, a.version, "--version");
  const store::MapRecord record = db.GetMap(version);
  const int floor_index = ChooseFloor(record, a.floor, a.db);
  CheckLayer(record, floor_index, info.map_layer, "--layer", a.db);
  store::MapLoadOptions load;
  load.floor_index = floor_index;
  load.layers = {info.map_layer};
  if (a.arrows) {
    CheckLayer(record, floor_index, layer::kFieldEast, "--arrows", a.db);
    CheckLayer(record, floor_index, layer::kFieldNorth, "--arrows", a.db);
    load.layers.push_back(layer::kFieldEast);
    load.layers.push_back(layer::kFieldNorth);
  }
  const SiteMap map = db.LoadMap(version, load);
  const FloorMap* floor = map.FindFloor(floor_index);
  MAGMAP_CHECK(floor != nullptr, "LoadMap returned no requested floor");

  const LocalEnu enu(site.origin);
  opt.tracks = LoadTracks(a.tracks, enu, floor_index);
  // The vertical currents the map solve was told of, on this floor, with the
  // current the map holds there (its statistics, `map solve`'s report).
  if (!a.no_currents) {
    if (const std::optional<MapSolveSummary> report = SolveReportFromText(record.statistics_json)) {
      for (const VerticalCurrent& c : report->currents) {
        if (c.at.floor_index != floor_index) continue;
        opt.currents.push_back({{c.at.east_m, c.at.north_m},
                                c.current_A,
                                std::isfinite(c.current_A) ? fmt::format("{:.1f} A", std::abs(c.current_A)) : "? A"});
      }
    }
  }
  std::string floor_name;
  for (const store::FloorInfo& f : db.ListFloors())
    if (f.index == floor_index) floor_name = f.name;
  opt.title = fmt::format("{}, floor {}{}: {}", site.name, floor_index,
                          floor_name.empty() ? "" : " (" + floor_name + ")", info.title);
  const GridSpec& g = floor->grid;
  opt.subtitle = fmt::format("map version {}{}  |  {} x {} nodes at {} m  |  ENU origin {}",
                             version, record.label.empty() ? "" : " '" + record.label + "'", g.nx,
                             g.ny, g.spacing_m, FormatLatLon(site.origin));

  const Heatmap heatmap = RenderHeatmap(*floor, which, opt);
  HeatmapWriteOptions wopt;
  wopt.enu = &enu;
  wopt.height_m = floor->height_m;
  wopt.png_level = a.png_level;
  const HeatmapFiles files = WriteHeatmap(heatmap, a.out, wopt);

  if (a.json) {
    PrintJson({{"png", files.png},
               {"world_file", files.world},
               {"world_file_wgs84", files.world_deg},
               {"width_px", heatmap.width_px},
               {"height_px", heatmap.height_px},
               {"layer", info.key},
               {"map_layer", info.map_layer},
               {"version", version},
               {"floor", floor_index},
               {"colormap", heatmap.colormap == ColormapKind::kDiverging ? "diverging" : "viridis"},
               {"lo", heatmap.lo},
               {"hi", heatmap.hi},
               {"px_east_m", heatmap.px_east_m},
               {"px_north_m", heatmap.px_north_m},
               {"map_px",
                {heatmap.map_px.x, heatmap.map_px.y, heatmap.map_px.width, heatmap.map_px.height}},
               {"nodes", heatmap.nodes},
               {"nodes_without_value", heatmap.nodes_without_value},
               {"tracks", opt.tracks.size()},
               {"currents", opt.currents.size()},
               {"render_s", heatmap.render_s},
               {"encode_s", files.encode_s},
               {"png_bytes", files.png_bytes}});
    return;
  }
  fmt::print("wrote {} ({} x {} px, {:.4g} m/px, {} {:.4g} .. {:.4g}) and {}\n", files.png,
             heatmap.width_px, heatmap.height_px, heatmap.px_east_m, info.map_layer, heatmap.lo,
             heatmap.hi, files.world);
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  std::string layers;
  for (const HeatmapLayerInfo& info : HeatmapLayers())
    layers += (layers.empty() ? "" : "|") + std::string(info.key);
  CLI::App* cmd = app.add_subcommand(
      "render", "Render a map layer of a site database as a heatmap PNG with a world file (.pgw)");
  cmd->add_option("DB", a->db, "Site database file")->required();
  cmd->add_option("--layer", a->layer, "Layer to draw: " + layers)->required();
  cmd->add_option("--version", a->version, "Map version (default: the latest)");
  cmd->add_option("--floor", a->floor, "Floor index (default: 0, or the map's first floor)");
  cmd->add_option("--tracks", a->tracks,
                  "Trajectory CSVs to draw over the map (east_m/north_m or lat_deg/lon_deg)");
  cmd->add_flag("--arrows", a->arrows, "Draw arrows of the horizontal field (F_E, F_N)");
  cmd->add_flag("--no-currents", a->no_currents,
                "Do not mark the vertical currents the map solve was told of (vertical_currents)");
  cmd->add_option("--size", a->size, "Image size WIDTHxHEIGHT in pixels, legend included")
      ->capture_default_str();
  cmd->add_option("--range", a->range,
                  "Colour limits LO,HI in the layer's unit (default: robust percentiles)");
  cmd->add_option("--clip-percentile", a->clip_percentile,
                  "Percentile giving the colour limits, in (50, 100]")
      ->capture_default_str();
  cmd->add_option("--png-level", a->png_level,
                  "zlib level 0..9 (default: the fast run-length setting; 9: smallest file)");
  cmd->add_option("--out", a->out, "Output PNG; FILE.pgw and FILE.wgs84.pgw are written beside it")
      ->required();
  cmd->add_flag("--json", a->json, "Print one JSON object");
  cmd->callback([a] { RunRender(*a); });
}

}  // namespace magmap::cli
