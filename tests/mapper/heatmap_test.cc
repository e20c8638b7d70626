// The heatmap renderer against synthetic layers whose values follow from the
// position (a ramp along east or north), so that the colour every pixel
// must have, the world file and the overlays can be predicted from the
// geometry of heatmap.h: output size and frame, the colour bar's gradient
// against published colour-map values, the world-file values, the diverging
// map's neutral zero, robust limits, tracks, grey no-data nodes, the files
// written and the errors.
#include "magmap/mapper/heatmap.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "magmap/mapper/colormap.h"
#include "magmap/navcore/errors.h"
#include "scratch_dir.h"

namespace magmap {
namespace {

// One 8-bit level: the rounding of a colour channel.
constexpr int kLevelTol = 1;
// The colour-map table (33 anchors, linear) against matplotlib's 256-entry
// viridis: within 1.7 levels (colormap.h), plus one level of rounding.
constexpr int kPublishedTol = 3;

using test::ScratchDir;

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// A demo-building-like floor: [-5, 65] x [-5, 45] m at 0.5 m (141 x 101).
FloorMap TestFloor() {
  FloorMap f;
  f.floor_index = 0;
  f.grid = GridSpec::FromExtent(-5.0, -5.0, 65.0, 45.0, 0.5);
  return f;
}

// A layer equal to a linear function of the node position.
void SetRamp(FloorMap* f, const char* name, double de, double dn, double c) {
  MapLayer& l = f->SetLayer(name, "");
  for (std::size_t k = 0; k < l.values.size(); ++k) {
    const Eigen::Vector2d p = f->grid.NodePosition(k);
    l.values[k] = de * p.x() + dn * p.y() + c;
  }
}

int ChannelDistance(const Rgb& a, const Rgb& b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

Rgb FromUnit(double r, double g, double b) {
  return {static_cast<std::uint8_t>(std::lround(255 * r)),
          static_cast<std::uint8_t>(std::lround(255 * g)),
          static_cast<std::uint8_t>(std::lround(255 * b))};
}

std::string Str(const Rgb& c) {
  return "(" + std::to_string(c.r) + ", " + std::to_string(c.g) + ", " + std::to_string(c.b) + ")";
}

HeatmapOptions Options(int w, int h) {
  HeatmapOptions o;
  o.width_px = w;
  o.height_px = h;
  return o;
}

TEST(ColormapTest, EndsAndCentreMatchThePublishedTables) {
  // matplotlib viridis entries 0, 128 and 255 (_viridis_data, CC0).
  EXPECT_LE(ChannelDistance(ColormapColor(ColormapKind::kViridis, 0.0),
                            FromUnit(0.267004, 0.004874, 0.329415)), kLevelTol);
  EXPECT_LE(ChannelDistance(ColormapColor(ColormapKind::kViridis, 128.0 / 255.0),
                            FromUnit(0.127568, 0.566949, 0.550556)), kPublishedTol);
  EXPECT_LE(ChannelDistance(ColormapColor(ColormapKind::kViridis, 1.0),
                            FromUnit(0.993248, 0.906157, 0.143936)), kLevelTol);
  // ColorBrewer RdBu reversed: #053061, #f7f7f7 at the centre, #67001f.
  EXPECT_EQ(ColormapColor(ColormapKind::kDiverging, 0.0), (Rgb{5, 48, 97}));
  EXPECT_EQ(ColormapColor(ColormapKind::kDiverging, 0.5), (Rgb{247, 247, 247}));
  EXPECT_EQ(ColormapColor(ColormapKind::kDiverging, 1.0), (Rgb{103, 0, 31}));
  // Clamped outside [0, 1]; NaN is the no-data grey.
  EXPECT_EQ(ColormapColor(ColormapKind::kViridis, -3.0), ColormapColor(ColormapKind::kViridis, 0.0));
  EXPECT_EQ(ColormapColor(ColormapKind::kViridis, 7.0), ColormapColor(ColormapKind::kViridis, 1.0));
  EXPECT_EQ(ColormapColor(ColormapKind::kDiverging, NAN), kNoDataRgb);
}

TEST(ColormapTest, ViridisLightnessRisesMonotonically) {
  // Perceptual order: the luma (Rec. 709) never decreases along the map.
  double prev = -1.0;
  for (const Rgb& c : ColormapTable(ColormapKind::kViridis)) {
    const double y = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
    EXPECT_GE(y, prev - 0.5) << Str(c);  // half a level of rounding
    prev = y;
  }
}

TEST(HeatmapTest, OutputDimensionsAndFrameAspect) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  for (auto [w, h] : {std::pair{800, 600}, std::pair{2000, 2000}, std::pair{1200, 400}}) {
    const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(w, h));
    EXPECT_EQ(hm.width_px, w);
    EXPECT_EQ(hm.height_px, h);
    ASSERT_EQ(hm.rgb.size(), static_cast<std::size_t>(w) * h * 3);
    // The frame lies inside the image, leaving the margins for the legend.
    EXPECT_GT(hm.map_px.x, 0);
    EXPECT_GT(hm.map_px.y, 0);
    EXPECT_LT(hm.map_px.x + hm.map_px.width, w);
    EXPECT_LT(hm.map_px.y + hm.map_px.height, h);
    // Square pixels up to the rounding to whole pixels of the frame.
    const double aspect_grid = static_cast<double>(f.grid.nx) / f.grid.ny;
    const double aspect_frame = static_cast<double>(hm.map_px.width) / hm.map_px.height;
    EXPECT_NEAR(aspect_frame, aspect_grid, aspect_grid * 2.0 / hm.map_px.height);
    EXPECT_NEAR(hm.px_east_m, hm.px_north_m, hm.px_east_m * 2.0 / hm.map_px.height);
    // The frame fills the space left in at least one direction.
    EXPECT_TRUE(hm.map_px.width > 0.5 * w || hm.map_px.height > 0.5 * h);
    EXPECT_EQ(hm.nodes, f.grid.NodeCount());
    EXPECT_EQ(hm.nodes_without_value, 0u);
  }
}

TEST(HeatmapTest, ColourBarShowsTheColourMapGradient) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(1200, 900));
  EXPECT_EQ(hm.colormap, ColormapKind::kViridis);
  const PixelRect& cb = hm.colorbar_px;
  ASSERT_GT(cb.height, 100);
  ASSERT_GT(cb.width, 5);
  EXPECT_GT(cb.x, hm.map_px.x + hm.map_px.width);  // beside the frame
  const int cx = cb.x + cb.width / 2;
  // Bottom row is lo, top row hi: the published viridis ends and middle.
  EXPECT_LE(ChannelDistance(hm.At(cx, cb.y + cb.height - 1), FromUnit(0.267004, 0.004874, 0.329415)),
            kPublishedTol)
      << Str(hm.At(cx, cb.y + cb.height - 1));
  EXPECT_LE(ChannelDistance(hm.At(cx, cb.y), FromUnit(0.993248, 0.906157, 0.143936)),
            kPublishedTol)
      << Str(hm.At(cx, cb.y));
  const int mid_row = cb.y + cb.height / 2;
  const double t_mid = 1.0 - (cb.height / 2 + 0.5) / cb.height;
  EXPECT_LE(ChannelDistance(hm.At(cx, mid_row), ColormapColor(ColormapKind::kViridis, t_mid)),
            kLevelTol);
  EXPECT_LE(ChannelDistance(hm.At(cx, mid_row), FromUnit(0.127568, 0.566949, 0.550556)),
            kPublishedTol + 2)  // the row is within half a row of t = 0.5
      << Str(hm.At(cx, mid_row));
  // A gradient: every tenth of the bar has its own colour of the map.
  for (int k = 1; k < 10; ++k) {
    const int row = cb.y + k * cb.height / 10;
    const double t = 1.0 - (row - cb.y + 0.5) / cb.height;
    EXPECT_LE(ChannelDistance(hm.At(cx, row), ColormapColor(ColormapKind::kViridis, t)), kLevelTol)
        << "row " << row;
    EXPECT_NE(hm.At(cx, row), hm.At(cx, cb.y + (k - 1) * cb.height / 10));
  }
}

TEST(HeatmapTest, PixelsHoldTheValueOfTheirPositionInTheWorldFile) {
  // A ramp along east with fixed limits: the colour of every frame pixel
  // follows from the east of its centre through the world file. This checks
  // the geometry (cell-centred frame, bilinear upsampling) independently of
  // the formulas for the world file.
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 1.0, 0.0, 0.0);  // value = east (m)
  SetRamp(&f, layer::kInclination, 0.0, 1.0, 0.0);  // value = north (m)
  HeatmapOptions o = Options(1000, 800);
  o.range = std::pair{-5.0, 65.0};
  const Heatmap he = RenderHeatmap(f, HeatmapLayer::kIntensity, o);
  o.range = std::pair{-5.0, 45.0};
  const Heatmap hn = RenderHeatmap(f, HeatmapLayer::kInclination, o);
  const std::array<Rgb, 256> lut = ColormapTable(ColormapKind::kViridis);
  const WorldFile w = he.WorldFileEnu();
  int checked = 0;
  for (int y = hn.map_px.y + 3; y < hn.map_px.y + hn.map_px.height - 3; y += 37) {
    for (int x = he.map_px.x + 3; x < he.map_px.x + he.map_px.width - 3; x += 41) {
      const double east = w.a * x + w.b * y + w.c;
      const double north = w.d * x + w.e * y + w.f;
      // Inside the node rectangle the bilinear ramp is exact; the lookup
      // table index may round either way (one entry).
      const double te = (std::clamp(east, -5.0, 65.0) + 5.0) / 70.0 * 255.0;
      const double tn = (std::clamp(north, -5.0, 45.0) + 5.0) / 50.0 * 255.0;
      auto near_entry = [&lut](const Rgb& c, double t) {
        const int k = static_cast<int>(std::lround(t));
        for (int d = -1; d <= 1; ++d)
          if (c == lut[std::clamp(k + d, 0, 255)]) return true;
        return false;
      };
      EXPECT_TRUE(near_entry(he.At(x, y), te)) << "x " << x << " east " << east;
      EXPECT_TRUE(near_entry(hn.At(x, y), tn)) << "y " << y << " north " << north;
      ++checked;
    }
  }
  EXPECT_GT(checked, 200);
}

TEST(HeatmapTest, WorldFileFromGridExtentAndImageSize) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(1000, 800));
  const GridSpec& g = f.grid;
  // The frame covers the cell extent: half a spacing beyond the outer nodes.
  const double west_m = g.origin_east_m - 0.5 * g.spacing_m;         // -5.25
  const double north_m = g.origin_north_m + (g.ny - 0.5) * g.spacing_m;  // 45.25
  const double px_e = g.nx * g.spacing_m / hm.map_px.width;
  const double px_n = g.ny * g.spacing_m / hm.map_px.height;
  const WorldFile w = hm.WorldFileEnu();
  EXPECT_EQ(w.a, px_e);
  EXPECT_EQ(w.d, 0.0);
  EXPECT_EQ(w.b, 0.0);
  EXPECT_EQ(w.e, -px_n);
  EXPECT_EQ(w.c, west_m + (0.5 - hm.map_px.x) * px_e);
  EXPECT_EQ(w.f, north_m - (0.5 - hm.map_px.y) * px_n);
  EXPECT_EQ(west_m, -5.25);
  EXPECT_EQ(north_m, 45.25);
  // The text reads back to the same six doubles.
  std::istringstream in(w.Text());
  double v[6];
  for (double& x : v) ASSERT_TRUE(in >> x);
  EXPECT_EQ(v[0], w.a);
  EXPECT_EQ(v[3], w.e);
  EXPECT_EQ(v[4], w.c);
  EXPECT_EQ(v[5], w.f);
  // The frame's outer corners through the world file: pixel (map_x - 1/2,
  // map_y - 1/2) is the upper-left corner of the cell extent.
  EXPECT_NEAR(w.a * (hm.map_px.x - 0.5) + w.c, west_m, 1e-9);
  EXPECT_NEAR(w.a * (hm.map_px.x + hm.map_px.width - 0.5) + w.c,
              g.origin_east_m + (g.nx - 0.5) * g.spacing_m, 1e-9);
  EXPECT_NEAR(w.e * (hm.map_px.y + hm.map_px.height - 0.5) + w.f, g.origin_north_m - 0.5 * g.spacing_m,
              1e-9);
}

TEST(HeatmapTest, DegreesWorldFilePlacesPixelsOnTheirGeodeticPosition) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(1000, 800));
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  const WorldFile w = hm.WorldFileDegrees(enu, 0.0);
  // 5e-8 deg is 4 mm (the affine map misses the curvature of the meridians
  // by ~1 mm over this 120 m image), under a twentieth of a 9 cm pixel.
  constexpr double kDegTol = 5e-8;
  for (auto [x, y] : {std::pair{0, 0}, std::pair{500, 400}, std::pair{999, 799}, std::pair{123, 701}}) {
    const Eigen::Vector2d p = hm.PixelCenter(x, y);
    const GeodeticPoint g = enu.ToGeodetic(Eigen::Vector3d(p.x(), p.y(), 0.0));
    EXPECT_NEAR(w.a * x + w.b * y + w.c, g.lon_deg, kDegTol);
    EXPECT_NEAR(w.d * x + w.e * y + w.f, g.lat_deg, kDegTol);
  }
}

TEST(HeatmapTest, SignedLayerUsesTheDivergingMapNeutralAtZero) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kDeviation, 0.4, 0.0, -12.0);  // zero at east = 30 m, -14 .. +14 deg
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kDeviation, Options(1200, 900));
  EXPECT_EQ(hm.colormap, ColormapKind::kDiverging);
  EXPECT_EQ(hm.lo, -hm.hi);
  EXPECT_GT(hm.hi, 10.0);
  const int x0 = static_cast<int>(std::lround(hm.ToPixel({30.0, 0.0}).x()));
  const int y = hm.map_px.y + hm.map_px.height / 3;
  EXPECT_LE(ChannelDistance(hm.At(x0, y), Rgb{247, 247, 247}), 2) << Str(hm.At(x0, y));
  // West of the zero line blue, east of it red.
  const Rgb west = hm.At(static_cast<int>(hm.ToPixel({5.0, 0.0}).x()), y);
  const Rgb east = hm.At(static_cast<int>(hm.ToPixel({55.0, 0.0}).x()), y);
  EXPECT_GT(west.b, west.r + 60) << Str(west);
  EXPECT_GT(east.r, east.b + 60) << Str(east);
  // The colour bar's middle row is the neutral centre too.
  const PixelRect& cb = hm.colorbar_px;
  EXPECT_LE(ChannelDistance(hm.At(cb.x + cb.width / 2, cb.y + cb.height / 2), Rgb{247, 247, 247}), 3);
}

TEST(HeatmapTest, RobustSymmetricLimitsIgnoreOutliers) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kAnomaly, 0.0, 0.2, -3.0);  // -4 .. +6 uT
  std::vector<double>& v = f.FindLayer(layer::kAnomaly)->values;
  for (std::size_t k = 0; k < v.size(); k += 200) v[k] = 500.0;  // 0.5 % spikes
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kAnomaly, Options(800, 600));
  // The 98th percentile of |v| over a ramp to 6 uT: just below 6.
  EXPECT_GT(hm.hi, 5.5);
  EXPECT_LT(hm.hi, 6.0);
  EXPECT_EQ(hm.lo, -hm.hi);
  HeatmapOptions full = Options(800, 600);
  full.clip_percentile = 100.0;
  EXPECT_EQ(RenderHeatmap(f, HeatmapLayer::kAnomaly, full).hi, 500.0);
}

TEST(HeatmapTest, TracksDrawnAlongTheirPath) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  HeatmapOptions o = Options(1200, 900);
  HeatmapTrack t;
  t.label = "walk";
  t.points_en_m = {{0.0, 10.0}, {50.0, 10.0}, {Eigen::Vector2d::Constant(NAN)}, {50.0, 30.0},
                   {10.0, 30.0}};
  o.tracks = {t};
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, o);
  const Heatmap plain = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(1200, 900));
  ASSERT_EQ(hm.track_colors.size(), 1u);
  const Rgb track = hm.track_colors[0];
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(25.0, 10.0), Eigen::Vector2d(40.0, 10.0),
                                   Eigen::Vector2d(30.0, 30.0)}) {
    const Eigen::Vector2d px = hm.ToPixel(p);
    const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    EXPECT_EQ(hm.At(x, y), track) << p.transpose();
    EXPECT_NE(plain.At(x, y), track);
    // Off the line: the layer, as without the track.
    EXPECT_EQ(hm.At(x, y + 25), plain.At(x, y + 25));
  }
  // The gap between the two parts is not drawn.
  const Eigen::Vector2d gap = hm.ToPixel({50.0, 20.0});
  EXPECT_EQ(hm.At(static_cast<int>(gap.x()), static_cast<int>(gap.y())),
            plain.At(static_cast<int>(gap.x()), static_cast<int>(gap.y())));
}

// A vertical current's marker: a ring with a dot (upward) or a cross
// (downward) centred on its position, white inside the ring, its label to
// the right; one outside the frame leaves the image as it was.
TEST(HeatmapTest, CurrentMarkersAreDrawnWhereTheCurrentIs) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  HeatmapOptions o = Options(1200, 900);
  o.currents = {{{20.0, 20.0}, 11.1, "11.1 A"}, {{40.0, 20.0}, -3.0, "3.0 A"}, {{30.0, 30.0}, NAN, "? A"}};
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, o);
  const Heatmap plain = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(1200, 900));
  const Rgb ink{33, 33, 33}, white{255, 255, 255};
  const auto at = [&](const Eigen::Vector2d& en, int dx, int dy) {
    const Eigen::Vector2d px = hm.ToPixel(en);
    return hm.At(static_cast<int>(std::lround(px.x())) + dx, static_cast<int>(std::lround(px.y())) + dy);
  };
  const Eigen::Vector2d up(20.0, 20.0), down(40.0, 20.0);
  EXPECT_LE(ChannelDistance(at(up, 0, 0), ink), 40) << Str(at(up, 0, 0));       // the dot
  EXPECT_LE(ChannelDistance(at(up, 0, 5), white), 40) << Str(at(up, 0, 5));     // inside the ring
  EXPECT_LE(ChannelDistance(at(up, 4, 4), white), 40) << Str(at(up, 4, 4));
  EXPECT_LE(ChannelDistance(at(up, 8, 0), ink), 90) << Str(at(up, 8, 0));       // the ring
  EXPECT_LE(ChannelDistance(at(down, 0, 0), ink), 40) << Str(at(down, 0, 0));   // the cross
  EXPECT_LE(ChannelDistance(at(down, 3, 3), ink), 90) << Str(at(down, 3, 3));
  EXPECT_LE(ChannelDistance(at(down, 0, 5), white), 40) << Str(at(down, 0, 5));
  // Of unknown sense: the ring alone, white inside.
  const Eigen::Vector2d unknown(30.0, 30.0);
  EXPECT_LE(ChannelDistance(at(unknown, 0, 0), white), 40) << Str(at(unknown, 0, 0));
  EXPECT_LE(ChannelDistance(at(unknown, 8, 0), ink), 90) << Str(at(unknown, 8, 0));
  // The label: dark pixels right of the marker that the plain map has not.
  int label_px = 0;
  for (int dy = -8; dy <= 8; ++dy)
    for (int dx = 12; dx <= 70; ++dx)
      label_px += ChannelDistance(at(up, dx, dy), ink) <= 40 ? 1 : 0;
  EXPECT_GT(label_px, 30);
  // Outside the frame or not finite: nothing drawn.
  o.currents = {{{500.0, 20.0}, 1.0, "far"}, {{NAN, 20.0}, 1.0, "nan"}};
  EXPECT_EQ(RenderHeatmap(f, HeatmapLayer::kIntensity, o).rgb, plain.rgb);
  // Near the frame's right edge the label goes left of the ring.
  o.currents = {{{64.0, 20.0}, 11.1, "11.1 A"}};
  const Heatmap edge = RenderHeatmap(f, HeatmapLayer::kIntensity, o);
  const Eigen::Vector2d e = edge.ToPixel({64.0, 20.0});
  int left_px = 0;
  for (int dy = -8; dy <= 8; ++dy)
    for (int dx = -70; dx <= -12; ++dx) {
      const int x = static_cast<int>(std::lround(e.x())) + dx, y = static_cast<int>(std::lround(e.y())) + dy;
      left_px += ChannelDistance(edge.At(x, y), ink) <= 40 ? 1 : 0;
    }
  EXPECT_GT(left_px, 30);
}

TEST(HeatmapTest, NodesWithoutValueAreGrey) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kCoverage, 0.05, 0.05, 0.0);
  std::vector<double>& v = f.FindLayer(layer::kCoverage)->values;
  std::size_t nan_nodes = 0;
  for (int j = 0; j < f.grid.ny; ++j)
    for (int i = 0; i < f.grid.nx; ++i) {
      const Eigen::Vector2d p = f.grid.NodePosition(i, j);
      if (p.x() >= 40.0 && p.y() >= 30.0) {
        v[f.grid.Index(i, j)] = NAN;
        ++nan_nodes;
      }
    }
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kCoverage, Options(1200, 900));
  EXPECT_EQ(hm.nodes_without_value, nan_nodes);
  int hatch = 0, plain = 0;
  for (double e = 42.0; e < 64.0; e += 0.7) {
    for (double n = 32.0; n < 44.0; n += 0.9) {
      const Eigen::Vector2d px = hm.ToPixel({e, n});
      const Rgb c = hm.At(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
      EXPECT_TRUE(c == kNoDataRgb || c == kNoDataHatchRgb) << Str(c);
      (c == kNoDataRgb ? plain : hatch) += 1;
    }
  }
  EXPECT_GT(plain, hatch);  // a light grey, hatched
  EXPECT_GT(hatch, 0);
  // Outside the block the layer's colours (no grey).
  const Eigen::Vector2d px = hm.ToPixel({20.0, 10.0});
  const Rgb c = hm.At(static_cast<int>(px.x()), static_cast<int>(px.y()));
  EXPECT_FALSE(c.r == c.g && c.g == c.b) << Str(c);
}

TEST(HeatmapTest, ArrowsNeedTheFieldLayersAndAreDrawn) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kDeviation, 0.0, 0.0, 0.0);  // all neutral
  HeatmapOptions o = Options(1000, 800);
  o.draw_arrows = true;
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kDeviation, o), InputError);
  f.SetLayer(layer::kFieldEast, "uT", 20.0);
  f.SetLayer(layer::kFieldNorth, "uT", 0.0);
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kDeviation, o);
  // Dark ink inside the frame, where the layer alone is the neutral white.
  int ink = 0;
  for (int y = hm.map_px.y + 2; y < hm.map_px.y + hm.map_px.height - 2; ++y)
    for (int x = hm.map_px.x + 2; x < hm.map_px.x + hm.map_px.width - 2; ++x)
      if (hm.At(x, y).r < 80) ++ink;
  EXPECT_GT(ink, 500);
}

TEST(HeatmapTest, LayerWithoutAnyValueRendersGrey) {
  FloorMap f = TestFloor();
  f.SetLayer(layer::kIntensity, "uT");  // all NaN
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(800, 600));
  EXPECT_EQ(hm.nodes_without_value, hm.nodes);
  const Rgb c = hm.At(hm.map_px.x + hm.map_px.width / 2, hm.map_px.y + hm.map_px.height / 2);
  EXPECT_TRUE(c == kNoDataRgb || c == kNoDataHatchRgb) << Str(c);
}

TEST(HeatmapTest, BadInputIsRefused) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  EXPECT_THROW(ParseHeatmapLayer("magnitude", "--layer"), InputError);
  EXPECT_EQ(ParseHeatmapLayer("uncertainty", "--layer"), HeatmapLayer::kUncertainty);
  try {
    ParseHeatmapLayer("magnitude", "--layer");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("deviation, intensity"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kDeviation, Options(800, 600)), InputError);
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, Options(100, 600)), InputError);
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, Options(20001, 600)), InputError);
  HeatmapOptions o = Options(800, 600);
  o.range = std::pair{5.0, 5.0};
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, o), InputError);
  o.range = std::pair{-1e50, 1e50};  // past float: had crashed the colour index
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, o), InputError);
  o.range = std::pair{-1e9, 1e9};  // the widest accepted renders
  EXPECT_NO_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, o));
  o.range.reset();
  o.clip_percentile = 40.0;
  EXPECT_THROW(RenderHeatmap(f, HeatmapLayer::kIntensity, o), InputError);
}

TEST(HeatmapTest, WritesThePngAndWorldFilesOrNothing) {
  FloorMap f = TestFloor();
  SetRamp(&f, layer::kIntensity, 0.1, 0.0, 45.0);
  const Heatmap hm = RenderHeatmap(f, HeatmapLayer::kIntensity, Options(900, 700));
  ScratchDir dir("magmap_heatmap");
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  HeatmapWriteOptions wo;
  wo.enu = &enu;
  const HeatmapFiles files = WriteHeatmap(hm, dir.File("map.png"), wo);
  EXPECT_EQ(files.world, dir.File("map.pgw"));
  EXPECT_EQ(files.world_deg, dir.File("map.wgs84.pgw"));
  const cv::Mat png = cv::imread(files.png, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 900);
  EXPECT_EQ(png.rows, 700);
  // The decoded pixels are the rendered ones (OpenCV decodes to B, G, R).
  const int x = hm.colorbar_px.x + 3, y = hm.colorbar_px.y + 10;
  const cv::Vec3b bgr = png.at<cv::Vec3b>(y, x);
  EXPECT_EQ((Rgb{bgr[2], bgr[1], bgr[0]}), hm.At(x, y));
  std::ifstream wf(files.world);
  std::stringstream text;
  text << wf.rdbuf();
  EXPECT_EQ(text.str(), hm.WorldFileEnu().Text());
  EXPECT_TRUE(Exists(files.world_deg));
  EXPECT_FALSE(Exists(files.png + ".tmp"));

  // Not a .png name: refused before anything is written.
  EXPECT_THROW(WriteHeatmap(hm, dir.File("map.jpg")), InputError);
  EXPECT_FALSE(Exists(dir.File("map.jpg")));
  // An unwritable place: RuntimeError, no file left behind.
  EXPECT_THROW(WriteHeatmap(hm, dir.File("missing/map.png")), RuntimeError);
  EXPECT_FALSE(Exists(dir.File("missing/map.png")));
}

}  // namespace
}  // namespace magmap
