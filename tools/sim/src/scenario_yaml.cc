// The scenario YAML reader (scenario_yaml.h).
#include "magmap/sim/scenario_yaml.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>

#include <Eigen/LU>
#include <yaml-cpp/yaml.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap::sim {
namespace {

class Ctx {
 public:
  explicit Ctx(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& key,
                         const std::string& msg) const {
    std::size_t line = 0;
    if (at.IsDefined() && !at.Mark().is_null()) line = static_cast<std::size_t>(at.Mark().line + 1);
    throw InputError(file_, line, key, msg);
  }

  void Keys(const YAML::Node& map, const std::string& path,
            std::initializer_list<const char*> allowed) const {
    if (!map.IsMap()) Fail(map, path, "expected a mapping");
    const std::set<std::string> ok(allowed.begin(), allowed.end());
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      if (!ok.count(k)) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Fail(kv.first, Join(path, k), "unknown key (expected one of: " + list + ")");
      }
    }
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  double Scalar(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) Fail(n, path, "expected a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) Fail(n, path, "must be finite");
      return v;
    } catch (const YAML::Exception&) {
      Fail(n, path, "expected a number, got '" + n.Scalar() + "'");
    }
  }
  double Num(const YAML::Node& map, const char* key, const std::string& path, double def) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    return Scalar(n, Join(path, key));
  }
  double NumReq(const YAML::Node& map, const char* key, const std::string& path) const {
    const YAML::Node n = map[key];
    if (!n) Fail(map, Join(path, key), "missing");
    return Scalar(n, Join(path, key));
  }
  double Positive(const YAML::Node& map, const char* key, const std::string& path,
                  double def) const {
    const double v = Num(map, key, path, def);
    if (!(v > 0.0)) Fail(map[key] ? map[key] : map, Join(path, key), "must be positive");
    return v;
  }
  double NonNegative(const YAML::Node& map, const char* key, const std::string& path,
                     double def) const {
    const double v = Num(map, key, path, def);
    if (!(v >= 0.0)) Fail(map[key] ? map[key] : map, Join(path, key), "must not be negative");
    return v;
  }
  int Int(const YAML::Node& map, const char* key, const std::string& path, int def) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    const double v = Scalar(n, Join(path, key));
    if (v != std::floor(v) || std::abs(v) > 1e9) Fail(n, Join(path, key), "expected an integer");
    return static_cast<int>(v);
  }
  std::uint64_t Seed(const YAML::Node& map, const char* key, const std::string& path,
                     std::uint64_t def) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    try {
      return n.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      Fail(n, Join(path, key), "expected a non-negative integer");
    }
  }
  bool Bool(const YAML::Node& map, const char* key, const std::string& path, bool def) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(n, Join(path, key), "expected true or false");
    }
  }
  std::string Str(const YAML::Node& map, const char* key, const std::string& path,
                  const std::string& def) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    if (!n.IsScalar()) Fail(n, Join(path, key), "expected text");
    return n.Scalar();
  }
  Eigen::VectorXd Vec(const YAML::Node& n, const std::string& path, int size) const {
    if (!n.IsSequence() || static_cast<int>(n.size()) != size)
      Fail(n, path, "expected a list of " + std::to_string(size) + " numbers");
    Eigen::VectorXd v(size);
    for (int i = 0; i < size; ++i) v(i) = Scalar(n[i], path + "[" + std::to_string(i) + "]");
    return v;
  }
  // Positions, spacings and counts: within 100 km of the origin (a route
  // point 1e7 m away had run the simulator for hours).
  Eigen::Vector2d Vec2(const YAML::Node& n, const std::string& path) const {
    const Eigen::Vector2d v = Vec(n, path, 2);
    if (v.cwiseAbs().maxCoeff() > 1e5) Fail(n, path, "must be within +-100000 (m)");
    return v;
  }
  Eigen::Vector3d Vec3(const YAML::Node& n, const std::string& path) const {
    return Vec(n, path, 3);
  }
  Eigen::Vector3d Vec3Or(const YAML::Node& map, const char* key, const std::string& path,
                         const Eigen::Vector3d& def) const {
    return map[key] ? Vec3(map[key], Join(path, key)) : def;
  }
  Eigen::Matrix3d Mat3(const YAML::Node& n, const std::string& path) const {
    if (!n.IsSequence() || n.size() != 3) Fail(n, path, "expected 3 rows of 3 numbers");
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i) m.row(i) = Vec3(n[i], path + "[" + std::to_string(i) + "]");
    return m;
  }
  std::vector<Eigen::Vector2d> Points2(const YAML::Node& n, const std::string& path,
                                       std::size_t min_count) const {
    if (!n.IsSequence() || n.size() < min_count)
      Fail(n, path, "expected a list of at least " + std::to_string(min_count) + " [east, north]");
    std::vector<Eigen::Vector2d> out;
    for (std::size_t i = 0; i < n.size(); ++i)
      out.push_back(Vec2(n[i], path + "[" + std::to_string(i) + "]"));
    return out;
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

std::string Idx(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

// Unix seconds of a civil date and "HH:MM:SS" UTC.
double UnixOf(const CivilDate& d, const std::string& hms, const Ctx& c, const YAML::Node& at,
              const std::string& path) {
  int h = 0, m = 0, s = 0;
  char c1 = 0, c2 = 0;
  std::istringstream in(hms);
  if (!(in >> h >> c1 >> m >> c2 >> s) || c1 != ':' || c2 != ':' || h < 0 || h > 23 || m < 0 ||
      m > 59 || s < 0 || s > 59)
    c.Fail(at, path, "expected a UTC time HH:MM:SS, got '" + hms + "'");
  return DaysFromCivil(d) * 86400.0 + h * 3600.0 + m * 60.0 + s;
}

void ParseSite(const Ctx& c, const YAML::Node& n, SiteSpec* site) {
  const std::string p = "site";
  c.Keys(n, p, {"name", "origin", "date", "start_time_utc", "seed", "floors", "buildings", "grid"});
  site->name = c.Str(n, "name", p, "site");
  const YAML::Node o = n["origin"];
  if (!o) c.Fail(n, "site.origin", "missing");
  c.Keys(o, "site.origin", {"lat_deg", "lon_deg", "height_m"});
  site->origin.lat_deg = c.NumReq(o, "lat_deg", "site.origin");
  site->origin.lon_deg = c.NumReq(o, "lon_deg", "site.origin");
  site->origin.height_m = c.Num(o, "height_m", "site.origin", 0.0);
  if (std::abs(site->origin.lat_deg) > 89.0)
    c.Fail(o["lat_deg"], "site.origin.lat_deg", "must be within +-89 degrees");
  if (std::abs(site->origin.lon_deg) > 180.0)
    c.Fail(o["lon_deg"], "site.origin.lon_deg", "must be within +-180 degrees");
  if (!n["date"]) c.Fail(n, "site.date", "missing");
  try {
    site->date = ParseIsoDate(c.Str(n, "date", p, ""), "site.date");
  } catch (const InputError& e) {
    c.Fail(n["date"], "site.date", "expected YYYY-MM-DD");
  }
  site->start_unix_s = UnixOf(site->date, c.Str(n, "start_time_utc", p, "09:00:00"), c,
                              n["start_time_utc"] ? n["start_time_utc"] : n,
                              "site.start_time_utc");
  site->seed = c.Seed(n, "seed", p, 1);
  if (const YAML::Node fl = n["floors"]) {
    if (!fl.IsSequence() || fl.size() == 0) c.Fail(fl, "site.floors", "expected a list");
    for (std::size_t i = 0; i < fl.size(); ++i) {
      const std::string fp = Idx("site.floors", i);
      c.Keys(fl[i], fp, {"id", "height_m", "name"});
      FloorLevel f;
      f.id = c.Int(fl[i], "id", fp, static_cast<int>(i));
      f.height_m = c.Num(fl[i], "height_m", fp, 0.0);
      f.name = c.Str(fl[i], "name", fp, "floor " + std::to_string(f.id));
      for (const FloorLevel& g : site->floors)
        if (g.id == f.id) c.Fail(fl[i], fp + ".id", "duplicate floor id");
      site->floors.push_back(f);
    }
  } else {
    site->floors.push_back(FloorLevel{0, 0.0, "ground"});
  }
  if (const YAML::Node b = n["buildings"]) {
    if (!b.IsSequence()) c.Fail(b, "site.buildings", "expected a list");
    for (std::size_t i = 0; i < b.size(); ++i) {
      const std::string bp = Idx("site.buildings", i);
      c.Keys(b[i], bp, {"name", "outline_m"});
      BuildingSpec bs;
      bs.name = c.Str(b[i], "name", bp, "building" + std::to_string(i));
      if (!b[i]["outline_m"]) c.Fail(b[i], bp + ".outline_m", "missing");
      bs.outline_m = c.Points2(b[i]["outline_m"], bp + ".outline_m", 3);
      site->buildings.push_back(bs);
    }
  }
  if (const YAML::Node g = n["grid"]) {
    c.Keys(g, "site.grid", {"min_m", "max_m", "spacing_m", "height_above_floor_m"});
    if (!g["min_m"] || !g["max_m"]) c.Fail(g, "site.grid", "needs min_m and max_m");
    site->grid.given = true;
    site->grid.min_m = c.Vec2(g["min_m"], "site.grid.min_m");
    site->grid.max_m = c.Vec2(g["max_m"], "site.grid.max_m");
    if (!(site->grid.max_m.array() > site->grid.min_m.array()).all())
      c.Fail(g["max_m"], "site.grid.max_m", "must be above min_m in east and north");
    site->grid.spacing_m = c.Positive(g, "spacing_m", "site.grid", 0.5);
    site->grid.height_above_floor_m = c.Num(g, "height_above_floor_m", "site.grid", 1.0);
  }
}

void ParseSources(const Ctx& c, const YAML::Node& n, SourcesSpec* s) {
  const std::string p = "sources";
  c.Keys(n, p, {"dipole_cutoff_m", "dipole_taper_m", "dipoles", "dipole_rows", "columns",
                "rebar", "conductors"});
  s->dipole_cutoff_m = c.Positive(n, "dipole_cutoff_m", p, 20.0);
  s->dipole_taper_m = c.NonNegative(n, "dipole_taper_m", p, 4.0);
  if (s->dipole_taper_m > s->dipole_cutoff_m)
    c.Fail(n["dipole_taper_m"], "sources.dipole_taper_m", "must not exceed dipole_cutoff_m");
  auto list = [&](const char* key) {
    const YAML::Node l = n[key];
    if (l && !l.IsSequence()) c.Fail(l, c.Join(p, key), "expected a list");
    return l;
  };
  if (const YAML::Node l = list("dipoles")) {
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string q = Idx("sources.dipoles", i);
      c.Keys(l[i], q, {"name", "position_m", "moment_Am2", "core_radius_m"});
      DipoleSpec d;
      d.name = c.Str(l[i], "name", q, "dipole" + std::to_string(i));
      if (!l[i]["position_m"] || !l[i]["moment_Am2"])
        c.Fail(l[i], q, "needs position_m and moment_Am2");
      d.p_enu_m = c.Vec3(l[i]["position_m"], q + ".position_m");
      d.moment_Am2 = c.Vec3(l[i]["moment_Am2"], q + ".moment_Am2");
      d.core_radius_m = c.Positive(l[i], "core_radius_m", q, 0.2);
      s->dipoles.push_back(d);
    }
  }
  if (const YAML::Node l = list("dipole_rows")) {
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string q = Idx("sources.dipole_rows", i);
      c.Keys(l[i], q, {"name", "from_m", "to_m", "spacing_m", "probability", "moment_std_Am2",
                       "core_radius_m"});
      DipoleRowSpec r;
      r.name = c.Str(l[i], "name", q, "row" + std::to_string(i));
      if (!l[i]["from_m"] || !l[i]["to_m"]) c.Fail(l[i], q, "needs from_m and to_m");
      r.from_m = c.Vec3(l[i]["from_m"], q + ".from_m");
      r.to_m = c.Vec3(l[i]["to_m"], q + ".to_m");
      r.spacing_m = c.Positive(l[i], "spacing_m", q, 6.0);
      r.probability = c.NonNegative(l[i], "probability", q, 0.5);
      if (r.probability > 1.0) c.Fail(l[i]["probability"], q + ".probability", "must be <= 1");
      r.moment_std_Am2 = c.NonNegative(l[i], "moment_std_Am2", q, 50.0);
      r.core_radius_m = c.Positive(l[i], "core_radius_m", q, 0.5);
      s->dipole_rows.push_back(r);
    }
  }
  if (const YAML::Node l = list("columns")) {
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string q = Idx("sources.columns", i);
      const YAML::Node e = l[i];
      c.Keys(e, q, {"name", "positions_m", "grid", "line", "base_m", "height_m", "volume_m3",
                    "chi_axial", "chi_transverse", "remanent_std_Am2", "piece_remanent_std_Am2",
                    "dipole_spacing_m", "core_radius_m"});
      ColumnSpec col;
      col.name = c.Str(e, "name", q, "columns" + std::to_string(i));
      if (e["positions_m"]) {
        col.positions_m = c.Points2(e["positions_m"], q + ".positions_m", 1);
      } else if (const YAML::Node g = e["grid"]) {
        c.Keys(g, q + ".grid", {"origin_m", "spacing_m", "count"});
        if (!g["origin_m"] || !g["spacing_m"] || !g["count"])
          c.Fail(g, q + ".grid", "needs origin_m, spacing_m and count");
        const Eigen::Vector2d o = c.Vec2(g["origin_m"], q + ".grid.origin_m");
        const Eigen::Vector2d sp = c.Vec2(g["spacing_m"], q + ".grid.spacing_m");
        const Eigen::Vector2d cnt = c.Vec2(g["count"], q + ".grid.count");
        if (cnt.x() < 1 || cnt.y() < 1 || cnt.x() * cnt.y() > 1e5 || cnt != cnt.array().floor().matrix())
          c.Fail(g["count"], q + ".grid.count", "expected two positive integers");
        for (int iy = 0; iy < cnt.y(); ++iy)
          for (int ix = 0; ix < cnt.x(); ++ix)
            col.positions_m.push_back(o + Eigen::Vector2d(ix * sp.x(), iy * sp.y()));
      } else if (const YAML::Node ln = e["line"]) {
        c.Keys(ln, q + ".line", {"from_m", "to_m", "spacing_m"});
        if (!ln["from_m"] || !ln["to_m"]) c.Fail(ln, q + ".line", "needs from_m and to_m");
        const Eigen::Vector2d a = c.Vec2(ln["from_m"], q + ".line.from_m");
        const Eigen::Vector2d b = c.Vec2(ln["to_m"], q + ".line.to_m");
        const double sp = c.Positive(ln, "spacing_m", q + ".line", 30.0);
        const int n_pts = static_cast<int>(std::floor((b - a).norm() / sp)) + 1;
        if (n_pts > 100000) c.Fail(ln, q + ".line", "too many columns");
        for (int k = 0; k < n_pts; ++k)
          col.positions_m.push_back(a + (b - a).normalized() * (k * sp));
      } else {
        c.Fail(e, q, "needs positions_m, grid or line");
      }
      col.base_m = c.Num(e, "base_m", q, 0.0);
      col.height_m = c.Positive(e, "height_m", q, 3.0);
      col.volume_m3 = c.NonNegative(e, "volume_m3", q, 0.05);
      col.chi_axial = c.NonNegative(e, "chi_axial", q, 60.0);
      col.chi_transverse = c.NonNegative(e, "chi_transverse", q, 2.0);
      col.remanent_std_Am2 = c.NonNegative(e, "remanent_std_Am2", q, col.remanent_std_Am2);
      col.piece_remanent_std_Am2 =
          c.NonNegative(e, "piece_remanent_std_Am2", q, col.piece_remanent_std_Am2);
      col.dipole_spacing_m = c.Positive(e, "dipole_spacing_m", q, 0.25);
      col.core_radius_m = c.Positive(e, "core_radius_m", q, 0.15);
      s->columns.push_back(col);
    }
  }
  if (const YAML::Node l = list("rebar")) {
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string q = Idx("sources.rebar", i);
      const YAML::Node e = l[i];
      c.Keys(e, q, {"name", "min_m", "max_m", "z_m", "cell_m", "steel_m3_per_m2", "chi_in_plane",
                    "chi_normal", "remanent_std_Am2", "core_radius_m"});
      RebarSpec r;
      r.name = c.Str(e, "name", q, "rebar" + std::to_string(i));
      if (!e["min_m"] || !e["max_m"]) c.Fail(e, q, "needs min_m and max_m");
      r.min_m = c.Vec2(e["min_m"], q + ".min_m");
      r.max_m = c.Vec2(e["max_m"], q + ".max_m");
      if (!(r.max_m.array() > r.min_m.array()).all())
        c.Fail(e["max_m"], q + ".max_m", "must be above min_m in east and north");
      r.z_m = c.Num(e, "z_m", q, 0.0);
      r.cell_m = c.Positive(e, "cell_m", q, 1.0);
      if ((r.max_m - r.min_m).prod() / (r.cell_m * r.cell_m) > 2e6)
        c.Fail(e["cell_m"], q + ".cell_m", "too many cells (more than 2 million)");
      r.steel_m3_per_m2 = c.NonNegative(e, "steel_m3_per_m2", q, 0.0113);
      r.chi_in_plane = c.NonNegative(e, "chi_in_plane", q, 30.0);
      r.chi_normal = c.NonNegative(e, "chi_normal", q, 2.0);
      r.remanent_std_Am2 = c.NonNegative(e, "remanent_std_Am2", q, r.remanent_std_Am2);
      r.core_radius_m = c.NonNegative(e, "core_radius_m", q, 0.0);
      s->rebar.push_back(r);
    }
  }
  if (const YAML::Node l = list("conductors")) {
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string q = Idx("sources.conductors", i);
      const YAML::Node e = l[i];
      c.Keys(e, q, {"name", "points_m", "current_A", "ac_amplitude_A", "ac_frequency_hz",
                    "core_radius_m"});
      ConductorSpec k;
      k.name = c.Str(e, "name", q, "conductor" + std::to_string(i));
      const YAML::Node pts = e["points_m"];
      if (!pts || !pts.IsSequence() || pts.size() < 2)
        c.Fail(pts ? pts : e, q + ".points_m", "expected at least two [east, north, up]");
      for (std::size_t j = 0; j < pts.size(); ++j)
        k.points_m.push_back(c.Vec3(pts[j], Idx(q + ".points_m", j)));
      k.current_A = c.Num(e, "current_A", q, 0.0);
      k.ac_amplitude_A = c.NonNegative(e, "ac_amplitude_A", q, 0.0);
      k.ac_frequency_hz = c.Positive(e, "ac_frequency_hz", q, 50.0);
      k.core_radius_m = c.Positive(e, "core_radius_m", q, 0.05);
      s->conductors.push_back(k);
    }
  }
}

// Triad keys with a unit suffix; `deg` converts angles-per-second to rad.
void ParseTriad(const Ctx& c, const YAML::Node& n, const std::string& p, const std::string& unit,
                double to_si, TriadModel* m, bool is_mag) {
  if (is_mag) {
    c.Keys(n, p, {"noise_std_uT", "hard_iron_uT", "hard_iron_std_uT", "soft_iron", "bias_std_uT",
                  "bias_rw_uT_sqrt_s", "scale_std", "misalignment_std_deg", "range_uT",
                  "quantum_uT"});
  } else {
    const std::string u = unit;
    const std::string k_noise = "noise_std_" + u, k_bias = "bias_" + u, k_bstd = "bias_std_" + u,
                      k_rw = "bias_rw_" + u + "_sqrt_s", k_range = "range_" + u,
                      k_q = "quantum_" + u;
    // Keys() takes C strings: check by hand.
    if (!n.IsMap()) c.Fail(n, p, "expected a mapping");
    const std::set<std::string> ok = {k_noise, k_bias, k_bstd, k_rw, "matrix", "scale_std",
                                      "misalignment_std_deg", k_range, k_q};
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (!ok.count(k)) {
        std::string list;
        for (const std::string& a : ok) list += (list.empty() ? "" : ", ") + a;
        c.Fail(kv.first, c.Join(p, k), "unknown key (expected one of: " + list + ")");
      }
    }
    m->noise_std = to_si * c.NonNegative(n, k_noise.c_str(), p, m->noise_std / to_si);
    if (n[k_bias]) m->bias = to_si * c.Vec3(n[k_bias], c.Join(p, k_bias));
    m->bias_std = to_si * c.NonNegative(n, k_bstd.c_str(), p, m->bias_std / to_si);
    m->bias_rw = to_si * c.NonNegative(n, k_rw.c_str(), p, m->bias_rw / to_si);
    if (n["matrix"]) m->matrix = c.Mat3(n["matrix"], p + ".matrix");
    m->range = to_si * c.Positive(n, k_range.c_str(), p, m->range / to_si);
    m->quantum = to_si * c.NonNegative(n, k_q.c_str(), p, m->quantum / to_si);
  }
  if (is_mag) {
    m->noise_std = c.NonNegative(n, "noise_std_uT", p, m->noise_std);
    if (n["hard_iron_uT"]) m->bias = c.Vec3(n["hard_iron_uT"], p + ".hard_iron_uT");
    m->bias_device_std = c.NonNegative(n, "hard_iron_std_uT", p, m->bias_device_std);
    if (n["soft_iron"]) {
      m->matrix = c.Mat3(n["soft_iron"], p + ".soft_iron");
      if (std::abs(m->matrix.determinant()) < 1e-6)
        c.Fail(n["soft_iron"], p + ".soft_iron", "is singular");
    }
    m->bias_std = c.NonNegative(n, "bias_std_uT", p, m->bias_std);
    m->bias_rw = c.NonNegative(n, "bias_rw_uT_sqrt_s", p, m->bias_rw);
    m->range = c.Positive(n, "range_uT", p, m->range);
    m->quantum = c.NonNegative(n, "quantum_uT", p, m->quantum);
  }
  m->scale_std = c.NonNegative(n, "scale_std", p, m->scale_std);
  m->misalignment_std_rad =
      DegToRad(c.NonNegative(n, "misalignment_std_deg", p, RadToDeg(m->misalignment_std_rad)));
}

void ParseDevice(const Ctx& c, const YAML::Node& n, Scenario* sc) {
  const std::string p = "device";
  c.Keys(n, p, {"name", "model", "mount", "mount_offset_deg", "waist_height_m", "lever_m", "seed",
                "rates_hz", "earth_rotation", "acc", "gyro", "mag", "baro", "gnss"});
  const std::string mount = c.Str(n, "mount", p, "waist");
  MountType mt;
  if (mount == "waist") {
    mt = MountType::kWaist;
  } else if (mount == "handheld") {
    mt = MountType::kHandheld;
  } else {
    c.Fail(n["mount"], "device.mount", "expected waist or handheld, got '" + mount + "'");
  }
  const std::string model = c.Str(n, "model", p, "default");
  if (model == "default") {
    sc->device = DefaultDevice(mt);
  } else if (model == "ideal") {
    sc->device = NoiseFreeDevice(mt);
  } else {
    c.Fail(n["model"], "device.model", "expected default or ideal, got '" + model + "'");
  }
  DeviceModel& d = sc->device;
  d.name = c.Str(n, "name", p, d.name);
  if (const YAML::Node o = n["mount_offset_deg"]) {
    c.Keys(o, "device.mount_offset_deg", {"yaw", "pitch", "roll"});
    d.mount.yaw_deg = c.Num(o, "yaw", "device.mount_offset_deg", d.mount.yaw_deg);
    d.mount.pitch_deg = c.Num(o, "pitch", "device.mount_offset_deg", d.mount.pitch_deg);
    d.mount.roll_deg = c.Num(o, "roll", "device.mount_offset_deg", d.mount.roll_deg);
  }
  d.mount.waist_height_m = c.Positive(n, "waist_height_m", p, d.mount.waist_height_m);
  d.mount.lever_m = c.Vec3Or(n, "lever_m", p, d.mount.lever_m);
  sc->device_seed = c.Seed(n, "seed", p, sc->site.seed + 1000);
  if (const YAML::Node r = n["rates_hz"]) {
    const std::string q = "device.rates_hz";
    c.Keys(r, q, {"acc", "gyro", "mag", "pressure", "gnss"});
    d.acc_rate_hz = c.Positive(r, "acc", q, d.acc_rate_hz);
    d.gyro_rate_hz = c.Positive(r, "gyro", q, d.gyro_rate_hz);
    d.mag_rate_hz = c.Positive(r, "mag", q, d.mag_rate_hz);
    d.pressure_rate_hz = c.NonNegative(r, "pressure", q, d.pressure_rate_hz);
    d.gnss.rate_hz = c.NonNegative(r, "gnss", q, d.gnss.rate_hz);
    for (const char* k : {"acc", "gyro", "mag"})
      if (c.Num(r, k, q, 100.0) > 1000.0) c.Fail(r[k], c.Join(q, k), "at most 1000 Hz");
    if (d.gnss.rate_hz > 20.0) c.Fail(r["gnss"], q + ".gnss", "at most 20 Hz");
  }
  d.earth_rotation = c.Bool(n, "earth_rotation", p, d.earth_rotation);
  if (n["acc"]) ParseTriad(c, n["acc"], "device.acc", "mps2", 1.0, &d.acc, false);
  if (n["gyro"]) ParseTriad(c, n["gyro"], "device.gyro", "dps", kRadPerDeg, &d.gyro, false);
  if (n["mag"]) ParseTriad(c, n["mag"], "device.mag", "uT", 1.0, &d.mag, true);
  if (const YAML::Node b = n["baro"]) {
    const std::string q = "device.baro";
    c.Keys(b, q, {"noise_std_hPa", "bias_hPa", "bias_std_hPa", "drift_hPa_sqrt_h", "quantum_hPa"});
    d.baro.noise_std_hPa = c.NonNegative(b, "noise_std_hPa", q, d.baro.noise_std_hPa);
    d.baro.bias_hPa = c.Num(b, "bias_hPa", q, d.baro.bias_hPa);
    d.baro.bias_std_hPa = c.NonNegative(b, "bias_std_hPa", q, d.baro.bias_std_hPa);
    d.baro.drift_hPa_sqrt_h = c.NonNegative(b, "drift_hPa_sqrt_h", q, d.baro.drift_hPa_sqrt_h);
    d.baro.quantum_hPa = c.NonNegative(b, "quantum_hPa", q, d.baro.quantum_hPa);
  }
  if (const YAML::Node g = n["gnss"]) {
    const std::string q = "device.gnss";
    c.Keys(g, q, {"enabled", "sigma_h_m", "sigma_v_m", "tau_s", "multipath_rate_per_h",
                  "multipath_sigma_m", "multipath_duration_s", "reacquire_s", "speed_noise_mps",
                  "satellites"});
    d.has_gnss = c.Bool(g, "enabled", q, d.has_gnss);
    d.gnss.sigma_h_m = c.NonNegative(g, "sigma_h_m", q, d.gnss.sigma_h_m);
    d.gnss.sigma_v_m = c.NonNegative(g, "sigma_v_m", q, d.gnss.sigma_v_m);
    d.gnss.tau_s = c.NonNegative(g, "tau_s", q, d.gnss.tau_s);
    d.gnss.multipath_rate_per_h =
        c.NonNegative(g, "multipath_rate_per_h", q, d.gnss.multipath_rate_per_h);
    d.gnss.multipath_sigma_m = c.NonNegative(g, "multipath_sigma_m", q, d.gnss.multipath_sigma_m);
    d.gnss.multipath_duration_s =
        c.Positive(g, "multipath_duration_s", q, d.gnss.multipath_duration_s);
    d.gnss.reacquire_s = c.NonNegative(g, "reacquire_s", q, d.gnss.reacquire_s);
    d.gnss.speed_noise_mps = c.NonNegative(g, "speed_noise_mps", q, d.gnss.speed_noise_mps);
    d.gnss.satellites = c.Int(g, "satellites", q, d.gnss.satellites);
  }
}

void ParseWalker(const Ctx& c, const YAML::Node& n, GaitOptions* g) {
  const std::string p = "walker";
  c.Keys(n, p, {"step_length_a_m", "step_length_b_m_s", "freq_min_hz", "freq_max_hz",
                "variability", "backward_length_factor", "side_length_factor",
                "vertical_amplitude_m", "vertical_harmonic", "ap_amplitude_m",
                "lateral_amplitude_m", "yaw_amplitude_deg", "pitch_amplitude_deg",
                "roll_amplitude_deg", "turn_rate_deg_s", "max_smooth_turn_deg", "curve_vertex_deg",
                "pivot_rate_deg_s", "ramp_s", "stairs_speed_mps", "sway_m", "sway_deg"});
  g->step_length_a_m = c.NonNegative(n, "step_length_a_m", p, g->step_length_a_m);
  g->step_length_b_m_s = c.NonNegative(n, "step_length_b_m_s", p, g->step_length_b_m_s);
  if (g->step_length_a_m == 0.0 && g->step_length_b_m_s == 0.0)
    c.Fail(n, "walker.step_length_a_m", "a and b cannot both be 0");
  g->freq_min_hz = c.Positive(n, "freq_min_hz", p, g->freq_min_hz);
  g->freq_max_hz = c.Positive(n, "freq_max_hz", p, g->freq_max_hz);
  if (g->freq_max_hz < g->freq_min_hz) c.Fail(n, "walker.freq_max_hz", "below freq_min_hz");
  g->variability = c.NonNegative(n, "variability", p, g->variability);
  if (g->variability > 0.2) c.Fail(n["variability"], "walker.variability", "at most 0.2");
  g->backward_length_factor = c.Positive(n, "backward_length_factor", p, g->backward_length_factor);
  g->side_length_factor = c.Positive(n, "side_length_factor", p, g->side_length_factor);
  g->vertical_amplitude_m = c.NonNegative(n, "vertical_amplitude_m", p, g->vertical_amplitude_m);
  g->vertical_harmonic = c.NonNegative(n, "vertical_harmonic", p, g->vertical_harmonic);
  g->ap_amplitude_m = c.NonNegative(n, "ap_amplitude_m", p, g->ap_amplitude_m);
  g->lateral_amplitude_m = c.NonNegative(n, "lateral_amplitude_m", p, g->lateral_amplitude_m);
  g->yaw_amplitude_deg = c.NonNegative(n, "yaw_amplitude_deg", p, g->yaw_amplitude_deg);
  g->pitch_amplitude_deg = c.NonNegative(n, "pitch_amplitude_deg", p, g->pitch_amplitude_deg);
  g->roll_amplitude_deg = c.NonNegative(n, "roll_amplitude_deg", p, g->roll_amplitude_deg);
  g->turn_rate_deg_s = c.Positive(n, "turn_rate_deg_s", p, g->turn_rate_deg_s);
  g->max_smooth_turn_deg = c.Positive(n, "max_smooth_turn_deg", p, g->max_smooth_turn_deg);
  if (g->max_smooth_turn_deg > 150.0)
    c.Fail(n["max_smooth_turn_deg"], "walker.max_smooth_turn_deg", "at most 150");
  g->curve_vertex_deg = c.NonNegative(n, "curve_vertex_deg", p, g->curve_vertex_deg);
  if (g->curve_vertex_deg > g->max_smooth_turn_deg)
    c.Fail(n["curve_vertex_deg"], "walker.curve_vertex_deg", "must not exceed max_smooth_turn_deg");
  g->pivot_rate_deg_s = c.Positive(n, "pivot_rate_deg_s", p, g->pivot_rate_deg_s);
  g->ramp_s = c.Positive(n, "ramp_s", p, g->ramp_s);
  g->stairs_speed_mps = c.Positive(n, "stairs_speed_mps", p, g->stairs_speed_mps);
  g->sway_m = c.NonNegative(n, "sway_m", p, g->sway_m);
  g->sway_deg = c.NonNegative(n, "sway_deg", p, g->sway_deg);
}

StepMode ParseMode(const Ctx& c, const YAML::Node& n, const std::string& path) {
  const std::string m = n.Scalar();
  if (m == "forward") return StepMode::kForward;
  if (m == "backward") return StepMode::kBackward;
  if (m == "left") return StepMode::kLeft;
  if (m == "right") return StepMode::kRight;
  c.Fail(n, path, "expected forward, backward, left or right, got '" + m + "'");
}

bool FloorKnown(const SiteSpec& site, int id) {
  for (const FloorLevel& f : site.floors)
    if (f.id == id) return true;
  return false;
}

RouteSpec ParseRoute(const Ctx& c, const YAML::Node& n, const std::string& p,
                     const SiteSpec& site, std::size_t index) {
  c.Keys(n, p, {"name", "type", "start_offset_s", "start_still_s", "end_still_s", "speed_mps",
                "mode", "closed", "laps", "checkpoints", "floor", "points", "lanes", "position_m",
                "initial_azimuth_deg", "gnss", "steps"});
  RouteSpec r;
  r.name = c.Str(n, "name", p, "route" + std::to_string(index));
  // An empty name had written the route into the output folder itself.
  if (r.name.empty()) c.Fail(n["name"], p + ".name", "must not be empty (it names a folder)");
  for (char ch : r.name)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_'))
      c.Fail(n["name"], p + ".name", "use letters, digits, '-' and '_' only (it names a folder)");
  const std::string type = c.Str(n, "type", p, "walk");
  r.start_offset_s = c.NonNegative(n, "start_offset_s", p, 0.0);
  r.start_still_s = c.NonNegative(n, "start_still_s", p, r.start_still_s);
  r.end_still_s = c.NonNegative(n, "end_still_s", p, r.end_still_s);
  const int floor0 = c.Int(n, "floor", p, site.floors.front().id);
  if (!FloorKnown(site, floor0)) c.Fail(n["floor"], p + ".floor", "unknown floor id");
  const bool gnss0 = c.Bool(n, "gnss", p, true);
  if (type == "rotations") {
    r.type = RouteType::kRotations;
    if (!n["position_m"]) c.Fail(n, p + ".position_m", "missing");
    r.position_m = c.Vec2(n["position_m"], p + ".position_m");
    r.floor = floor0;
    r.gnss = gnss0;
    r.initial_azimuth_rad = DegToRad(c.Num(n, "initial_azimuth_deg", p, 0.0));
    const YAML::Node st = n["steps"];
    if (!st || !st.IsSequence() || st.size() == 0) c.Fail(st ? st : n, p + ".steps", "expected a list");
    for (std::size_t i = 0; i < st.size(); ++i) {
      const std::string q = Idx(p + ".steps", i);
      c.Keys(st[i], q, {"axis", "angle_deg", "duration_s", "pause_s"});
      RotationStep rs;
      const YAML::Node ax = st[i]["axis"];
      if (!ax) c.Fail(st[i], q + ".axis", "missing");
      if (ax.IsScalar()) {
        const std::string a = ax.Scalar();
        if (a == "x") rs.axis_body = Eigen::Vector3d::UnitX();
        else if (a == "y") rs.axis_body = Eigen::Vector3d::UnitY();
        else if (a == "z") rs.axis_body = Eigen::Vector3d::UnitZ();
        else c.Fail(ax, q + ".axis", "expected x, y, z or [x, y, z]");
      } else {
        rs.axis_body = c.Vec3(ax, q + ".axis");
        if (rs.axis_body.norm() < 1e-9) c.Fail(ax, q + ".axis", "must not be zero");
        rs.axis_body.normalize();
      }
      rs.angle_rad = DegToRad(c.NumReq(st[i], "angle_deg", q));
      rs.duration_s = c.Positive(st[i], "duration_s", q, 2.0);
      rs.pause_s = c.NonNegative(st[i], "pause_s", q, 0.0);
      r.rotations.push_back(rs);
    }
    return r;
  }
  if (type != "walk") c.Fail(n["type"], p + ".type", "expected walk or rotations, got '" + type + "'");
  double speed = c.Positive(n, "speed_mps", p, 1.3);
  if (speed > 3.0 || speed < 0.1)
    c.Fail(n["speed_mps"], p + ".speed_mps", "a walker goes at 0.1 to 3 m/s");
  StepMode mode = n["mode"] ? ParseMode(c, n["mode"], p + ".mode") : StepMode::kForward;
  const std::string cps = c.Str(n, "checkpoints", p, "all");
  if (cps != "all" && cps != "listed" && cps != "none")
    c.Fail(n["checkpoints"], p + ".checkpoints", "expected all, listed or none");
  bool gnss = gnss0;
  int floor = floor0;
  if (n["points"] && n["lanes"]) c.Fail(n, p, "give points or lanes, not both");
  if (const YAML::Node pts = n["points"]) {
    if (!pts.IsSequence() || pts.size() < 2)
      c.Fail(pts, p + ".points", "expected a list of at least two points");
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::string q = Idx(p + ".points", i);
      const YAML::Node e = pts[i];
      RouteVertex v;
      bool cp_listed = false;
      if (e.IsSequence()) {
        v.p_m = c.Vec2(e, q);
      } else {
        c.Keys(e, q, {"p", "floor", "pause_s", "checkpoint", "label", "mode", "speed_mps", "gnss"});
        if (!e["p"]) c.Fail(e, q + ".p", "missing");
        v.p_m = c.Vec2(e["p"], q + ".p");
        floor = c.Int(e, "floor", q, floor);
        if (!FloorKnown(site, floor)) c.Fail(e["floor"], q + ".floor", "unknown floor id");
        v.pause_s = c.NonNegative(e, "pause_s", q, 0.0);
        cp_listed = c.Bool(e, "checkpoint", q, cps == "all");
        v.label = c.Str(e, "label", q, "");
        if (e["mode"]) mode = ParseMode(c, e["mode"], q + ".mode");
        speed = c.Positive(e, "speed_mps", q, speed);
        if (speed > 3.0 || speed < 0.1)
          c.Fail(e["speed_mps"], q + ".speed_mps", "a walker goes at 0.1 to 3 m/s");
        gnss = c.Bool(e, "gnss", q, gnss);
        if (e["checkpoint"]) {
          v.checkpoint = cp_listed;
        } else {
          v.checkpoint = cps == "all";
        }
      }
      if (e.IsSequence()) v.checkpoint = cps == "all";
      if (cps == "none") v.checkpoint = false;
      v.floor = floor;
      v.mode = mode;
      v.speed_mps = speed;
      v.gnss = gnss;
      if (!r.vertices.empty() && (v.p_m - r.vertices.back().p_m).norm() < 0.01)
        c.Fail(e, q, "less than 1 cm from the previous point");
      r.vertices.push_back(v);
    }
    const bool closed = c.Bool(n, "closed", p, false);
    const int laps = c.Int(n, "laps", p, 1);
    if (laps < 1 || laps > 1000) c.Fail(n["laps"], p + ".laps", "expected 1..1000");
    if (laps > 1 && !closed) c.Fail(n["laps"], p + ".laps", "laps need closed: true");
    if (closed) {
      if ((r.vertices.back().p_m - r.vertices.front().p_m).norm() < 0.01)
        c.Fail(n["closed"], p + ".closed", "the last point already equals the first");
      RouteVertex v = r.vertices.front();
      v.pause_s = 0.0;
      v.mode = r.vertices.back().mode;
      v.speed_mps = r.vertices.back().speed_mps;
      v.gnss = r.vertices.back().gnss;
      r.vertices.push_back(v);
      // Further laps repeat the loop (its first point is the closing one).
      const std::vector<RouteVertex> lap(r.vertices.begin() + 1, r.vertices.end());
      for (int k = 1; k < laps; ++k) r.vertices.insert(r.vertices.end(), lap.begin(), lap.end());
    }
  } else if (const YAML::Node l = n["lanes"]) {
    const std::string q = p + ".lanes";
    c.Keys(l, q, {"from_m", "to_m", "spacing_m", "along", "pause_s"});
    if (!l["from_m"] || !l["to_m"]) c.Fail(l, q, "needs from_m and to_m");
    const Eigen::Vector2d a = c.Vec2(l["from_m"], q + ".from_m");
    const Eigen::Vector2d b = c.Vec2(l["to_m"], q + ".to_m");
    const double sp = c.Positive(l, "spacing_m", q, 2.5);
    const std::string along = c.Str(l, "along", q, "east");
    if (along != "east" && along != "north") c.Fail(l["along"], q + ".along", "expected east or north");
    const double pause = c.NonNegative(l, "pause_s", q, 0.0);
    const int ax = along == "east" ? 0 : 1, ac = 1 - ax;
    const double span = std::abs(b(ac) - a(ac));
    if (std::abs(b(ax) - a(ax)) < 1.0) c.Fail(l, q, "lanes shorter than 1 m");
    const int n_lanes = static_cast<int>(std::floor(span / sp + 1e-9)) + 1;
    if (n_lanes > 10000) c.Fail(l["spacing_m"], q + ".spacing_m", "too many lanes");
    const double dir = b(ac) >= a(ac) ? 1.0 : -1.0;
    for (int k = 0; k < n_lanes; ++k) {
      const bool forward = k % 2 == 0;
      for (int end = 0; end < 2; ++end) {
        RouteVertex v;
        v.p_m(ac) = a(ac) + dir * k * sp;
        v.p_m(ax) = (forward == (end == 0)) ? a(ax) : b(ax);
        v.floor = floor;
        v.mode = mode;
        v.speed_mps = speed;
        v.gnss = gnss;
        v.pause_s = (k == 0 && end == 0) ? 0.0 : pause;
        v.checkpoint = cps != "none";
        r.vertices.push_back(v);
      }
    }
    if (r.vertices.size() >= 2) r.vertices.back().pause_s = 0.0;
  } else {
    c.Fail(n, p, "a walk route needs points or lanes");
  }
  return r;
}

Scenario Parse(const YAML::Node& root, const std::string& file) {
  const Ctx c(file);
  if (!root.IsMap()) c.Fail(root, "", "expected a mapping with site, sources, device, routes");
  c.Keys(root, "", {"site", "sources", "device", "walker", "output", "routes"});
  Scenario sc;
  sc.path = file;
  if (!root["site"]) c.Fail(root, "site", "missing");
  ParseSite(c, root["site"], &sc.site);
  if (root["sources"]) ParseSources(c, root["sources"], &sc.sources);
  sc.device = DefaultDevice(MountType::kWaist);
  sc.device_seed = sc.site.seed + 1000;
  if (root["device"]) ParseDevice(c, root["device"], &sc);
  if (root["walker"]) ParseWalker(c, root["walker"], &sc.gait);
  if (const YAML::Node o = root["output"]) {
    c.Keys(o, "output", {"truth_rate_hz"});
    sc.truth_rate_hz = c.Positive(o, "truth_rate_hz", "output", sc.truth_rate_hz);
    if (sc.truth_rate_hz > 1000.0) c.Fail(o["truth_rate_hz"], "output.truth_rate_hz", "at most 1000 Hz");
  }
  const YAML::Node routes = root["routes"];
  if (!routes) c.Fail(root, "routes", "missing (a scenario needs at least one route)");
  if (!routes.IsSequence() || routes.size() == 0) c.Fail(routes, "routes", "expected a list");
  for (std::size_t i = 0; i < routes.size(); ++i) {
    RouteSpec r = ParseRoute(c, routes[i], Idx("routes", i), sc.site, i);
    // A day at most (a pause of 1e12 s had run out of memory): the walk's
    // length at its speeds, the pauses, the rotations and the still times.
    double duration_s = r.start_still_s + r.end_still_s;  // start_offset_s only shifts the clock
    for (std::size_t k = 0; k < r.vertices.size(); ++k) {
      duration_s += r.vertices[k].pause_s;
      if (k + 1 < r.vertices.size())
        duration_s += (r.vertices[k + 1].p_m - r.vertices[k].p_m).norm() / r.vertices[k].speed_mps;
    }
    for (const RotationStep& st : r.rotations) duration_s += st.duration_s + st.pause_s;
    if (!(duration_s <= 86400.0))
    {
      char took[64];
      std::snprintf(took, sizeof took, "takes %.4g s; a route takes at most a day (86400 s)", duration_s);
      c.Fail(routes[i], Idx("routes", i), took);
    }
    for (const RouteSpec& o : sc.routes)
      if (o.name == r.name) c.Fail(routes[i]["name"], Idx("routes", i) + ".name", "duplicate route name");
    sc.routes.push_back(std::move(r));
  }
  return sc;
}

}  // namespace

Scenario ParseScenario(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(name, static_cast<std::size_t>(e.mark.line + 1), "", e.msg);
  }
  try {
    return Parse(root, name);
  } catch (const YAML::Exception& e) {  // a structural surprise yaml-cpp noticed first
    throw InputError(name, e.mark.is_null() ? 0 : static_cast<std::size_t>(e.mark.line + 1), "",
                     e.msg);
  }
}

Scenario LoadScenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the scenario file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseScenario(ss.str(), path);
}

}  // namespace magmap::sim
