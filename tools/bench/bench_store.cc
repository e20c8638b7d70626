// Benchmarks of the site database (store/): writing and reading back the
// layers of a 1M-node map, and importing one hour of 100 Hz survey samples.
// Each run uses a fresh database in a scratch directory under /tmp (a real
// disk here; commits fsync, synchronous=FULL), removed afterwards.
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "bench_registry.h"
#include "magmap/navcore/site_map.h"
#include "magmap/store/site_database.h"

namespace magmap::bench {
namespace {

// A scratch directory for one run.
class Scratch {
 public:
  Scratch() {
    char tmpl[] = "/tmp/magmap_bench_store_XXXXXX";
    const char* d = mkdtemp(tmpl);
    path_ = d != nullptr ? d : "/tmp";
  }
  ~Scratch() {
    for (const char* suffix : {"", "-wal", "-shm"}) ::unlink((db() + suffix).c_str());
    ::rmdir(path_.c_str());
  }
  std::string db() const { return path_ + "/site.db"; }

 private:
  std::string path_;
};

store::SiteDatabase CreateSite(const std::string& path, double side_m, double spacing_m) {
  store::SiteInfo site;
  site.name = "bench campus";
  site.origin = GeodeticPoint{46.5191, 6.5668, 400.0};
  store::FloorSpec f;
  f.index = 0;
  f.extent = store::Extent{0.0, 0.0, side_m, side_m};
  f.spacing_m = spacing_m;
  return store::SiteDatabase::Create(path, site, {f});
}

// The layers a solve writes (DESIGN.md "Survey mode" outputs), doubles.
constexpr const char* kLayers[] = {layer::kFieldEast,   layer::kFieldNorth,
                                   layer::kFieldUp,     layer::kDeviation,
                                   layer::kSigmaDeviation, layer::kIntensity,
                                   layer::kAnomaly,     layer::kInclination,
                                   layer::kCoverage};
constexpr int kLayerCount = sizeof(kLayers) / sizeof(kLayers[0]);

std::vector<Measurement> BenchMap(const BenchContext& ctx) {
  // 1000 x 1000 nodes (a 999 m campus at 1 m); quick: 100 x 100.
  const double side_m = ctx.quick ? 99.0 : 999.0;
  Scratch dir;
  store::SiteDatabase db = CreateSite(dir.db(), side_m, 1.0);
  store::MapWrite w;
  FloorMap f;
  f.grid = db.GetFloor(0).grid;
  for (int l = 0; l < kLayerCount; ++l) {
    MapLayer& layer = f.SetLayer(kLayers[l], "");
    for (std::size_t k = 0; k < layer.values.size(); ++k)
      layer.values[k] = l + std::sin(1e-3 * static_cast<double>(k));
  }
  const double nodes = static_cast<double>(f.grid.NodeCount());
  const double mb = nodes * kLayerCount * 8 / 1e6;
  w.map.floors.push_back(std::move(f));
  std::int64_t version = 0;
  const double write_s = TimeSeconds([&] { version = db.WriteMap(w); });
  SiteMap back;
  const double read_s = TimeSeconds([&] { back = db.LoadMap(version); });
  if (back.NodeCount() != w.map.NodeCount()) std::abort();  // the bench must read what it wrote
  const auto le_1s = [](double s) { return s <= 1.0; };
  return {{"write (1 transaction)", write_s, "s", ctx.quick ? "" : "<= 1 s",
           ctx.quick ? std::function<bool(double)>() : le_1s},
          {"read back", read_s, "s", ctx.quick ? "" : "<= 1 s",
           ctx.quick ? std::function<bool(double)>() : le_1s},
          {"write throughput", mb / write_s, "MB/s", "", {}},
          {"read throughput", mb / read_s, "MB/s", "", {}}};
}

std::vector<Measurement> BenchSurvey(const BenchContext& ctx) {
  // One hour at 100 Hz of acc, gyro and mag (360 000 samples each); quick:
  // one minute.
  const std::size_t n = ctx.quick ? 6000 : 360000;
  SensorLog log;
  log.source_path = "bench.csv";
  log.format = "magmap-csv";
  log.axes = AxisConvention::kAndroid;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.01 * static_cast<double>(i);
    log.acc_mps2.push_back({t, Eigen::Vector3d(std::sin(t), std::cos(t), 9.81)});
    log.gyro_radps.push_back({t, Eigen::Vector3d(0.01 * std::sin(3 * t), 0.0, 0.2)});
    log.mag_uT.push_back({t, Eigen::Vector3d(20.0 + std::sin(t), 5.0, -42.0)});
  }
  Scratch dir;
  store::SiteDatabase db = CreateSite(dir.db(), 10.0, 1.0);
  std::int64_t id = 0;
  const double import_s = TimeSeconds([&] { id = db.ImportSurvey(log); });
  SensorLog back;
  const double load_s = TimeSeconds([&] { back = db.LoadSurvey(id); });
  if (back.mag_uT.size() != n) std::abort();
  const double mb = static_cast<double>(3 * n * 32) / 1e6;
  return {{"import", import_s, "s", ctx.quick ? "" : "<= 2 s",
           ctx.quick ? std::function<bool(double)>()
                     : std::function<bool(double)>([](double s) { return s <= 2.0; })},
          {"load back", load_s, "s", "", {}},
          {"import throughput", mb / import_s, "MB/s", "", {}}};
}

MAGMAP_BENCH_CASE({"Site database", "1M-node map, 9 layers",
                   "WriteMap then LoadMap of 1000 x 1000 nodes x 9 double layers (72 MB), "
                   "fresh WAL database, synchronous=FULL",
                   BenchMap});
MAGMAP_BENCH_CASE({"Site database", "1 h survey import",
                   "ImportSurvey then LoadSurvey of 1 h of 100 Hz acc + gyro + mag "
                   "(3 x 360 000 samples, 34.6 MB of blobs)",
                   BenchSurvey});

}  // namespace
}  // namespace magmap::bench
