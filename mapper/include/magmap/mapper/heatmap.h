// Heatmaps: one layer of one floor of a site map drawn as a map figure (a
// PNG with a world file), for people and for GIS tools.
//
// The figure: the layer upsampled bilinearly (the site map's own model,
// site_map.h) to the map frame, coloured with a sequential map (viridis) or,
// for signed layers (deviation, anomaly), a diverging one centred on zero
// with symmetric limits; nodes without a value in a hatched grey; ENU axes
// with ticks in metres; a colour bar with ticks and the unit; a scale bar of
// a round length; a north arrow (the ENU grid is north-up, so north is the
// top of the image); optionally arrows of the horizontal field (F_E, F_N)
// and tracks drawn over the map; a title.
//
// Geometry: a node is the centre of its grid cell, so the map frame covers
// the cell extent [e0 - s/2, e0 + (nx - 1/2) s] x [n0 - s/2, n0 + (ny - 1/2) s]
// (s the spacing; the GIS "pixel is area" convention), and the frame is
// fitted into the image with the grid's aspect ratio, leaving the margins
// for the legend. Its pixel sizes (m/px) are
//   px_e = nx s / map_width_px,   px_n = ny s / map_height_px
// (equal to within one pixel over the frame: whole pixels). Pixel (x, y)
// (column, row; row 0 at the top) has its centre at
//   east  = west_m  + (x - map_x + 1/2) px_e
//   north = north_m - (y - map_y + 1/2) px_n
// with (map_x, map_y) the frame's upper-left pixel and (west_m, north_m)
// its outer upper-left corner. Outside the node rectangle (the outer half
// cell) the layer is clamped to the border, as the site map's lookup is.
//
// World file (ESRI; six lines A, D, B, E, C, F of the affine map from the
// pixel (column x, row y) to the world, X = A x + B y + C, Y = D x + E y + F,
// with (C, F) the centre of the upper-left pixel of the whole image):
//   A = px_e, D = 0, B = 0, E = -px_n,
//   C = west_m + (1/2 - map_x) px_e,   F = north_m - (1/2 - map_y) px_n
// in the site's local ENU metres. No .prj is written: local ENU is no
// registered CRS (docs/formats.md, "Heatmaps", gives a custom PROJ string
// and the optional degrees world file).
//
// Colour limits: signed layers [-L, L] with L the clip_percentile of |v|;
// others [P(100 - q), P(q)] of the values (coverage from 0); values beyond
// are drawn in the end colours and the colour bar gets a pointed end.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "magmap/mapper/colormap.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/site_map.h"

namespace magmap {

// The layers a heatmap can show (the CLI's --layer values).
enum class HeatmapLayer { kDeviation, kIntensity, kAnomaly, kInclination, kUncertainty, kCoverage };

struct HeatmapLayerInfo {
  HeatmapLayer layer;
  const char* key;        // --layer value: "deviation", ...
  const char* map_layer;  // the site-map layer drawn: layer::kDeviation, ...
  const char* title;      // long name for titles: "compass deviation"
  const char* legend;     // colour-bar label with the unit (UTF-8): "deviation (°)"
  bool is_signed;         // diverging colours, limits symmetric about zero
};

const HeatmapLayerInfo& GetHeatmapLayerInfo(HeatmapLayer layer);
// All layers, in the order of the enum.
const std::vector<HeatmapLayerInfo>& HeatmapLayers();
// Parses a --layer value; InputError (naming `field`) listing the valid
// values when `text` is none of them.
HeatmapLayer ParseHeatmapLayer(const std::string& text, const std::string& field);

// A polyline over the map in the site's ENU frame (metres). A point with a
// NaN coordinate breaks the line (a gap, another floor).
struct HeatmapTrack {
  std::string label;  // legend text (empty: "track N")
  std::vector<Eigen::Vector2d> points_en_m;
};

// A vertical current through the floor (the map solve's,
// `MapSolveSummary::currents`) at a point over the map (site ENU, metres),
// drawn as the symbol of a current out of the floor (a ring with a dot:
// upward, current_A > 0), into it (a ring with a cross: downward) or of
// unknown sense (the ring alone: current_A NaN or 0), its label beside it
// (right of the ring, left of it near the frame's right edge).
struct HeatmapCurrentMarker {
  Eigen::Vector2d at_en_m = Eigen::Vector2d::Zero();
  double current_A = NAN;
  std::string label;  // e.g. "11.1 A"
};

struct HeatmapOptions {
  int width_px = 1600;  // whole image, legend included
  int height_px = 1200;
  std::string title;     // first line (empty: the layer's title)
  std::string subtitle;  // second, smaller line (may be empty)
  // Arrows of the horizontal field; the floor needs F_E_uT and F_N_uT.
  bool draw_arrows = false;
  std::vector<HeatmapTrack> tracks;
  std::vector<HeatmapCurrentMarker> currents;  // outside the frame: not drawn
  // Percentile (of |v| for signed layers) giving the colour limits; in
  // (50, 100]. 100 is the full range.
  double clip_percentile = 98.0;
  // Explicit colour limits (lo < hi, layer units) instead of percentiles.
  std::optional<std::pair<double, double>> range;

  static constexpr int kMinSizePx = 240;
  static constexpr int kMaxSizePx = 20000;
  static constexpr double kMaxPixels = 1.2e8;  // 360 MB of RGB
  // Throws InputError (field "--size", "--range", ...) on a bad value.
  void Validate() const;
};

// An ESRI world file: X = a x + b y + c, Y = d x + e y + f for the pixel
// (column x, row y), (c, f) the centre of the upper-left pixel.
struct WorldFile {
  double a = 1.0;  // pixel size along X
  double d = 0.0;  // rotation terms
  double b = 0.0;
  double e = -1.0;  // minus the pixel size along Y (rows run south)
  double c = 0.0;
  double f = 0.0;
  // The six lines A, D, B, E, C, F, each a double printed to read back exactly.
  std::string Text() const;
};

struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;  // upper-left pixel and size
  bool Contains(int px, int py) const {
    return px >= x && px < x + width && py >= y && py < y + height;
  }
};

// A rendered heatmap: the pixels and where things are on them.
struct Heatmap {
  int width_px = 0;
  int height_px = 0;
  std::vector<std::uint8_t> rgb;  // row-major, top row first, 3 bytes (R, G, B)

  HeatmapLayer layer = HeatmapLayer::kDeviation;
  ColormapKind colormap = ColormapKind::kViridis;
  double lo = 0.0, hi = 1.0;  // colour limits (layer units)
  PixelRect map_px;           // the map frame
  PixelRect colorbar_px;      // the colour ramp: bottom row = lo, top row = hi
  double west_m = 0.0;        // ENU of the frame's outer upper-left corner
  double north_m = 0.0;
  double px_east_m = 1.0;     // pixel size (m/px)
  double px_north_m = 1.0;
  double scale_bar_m = 0.0;   // length of the scale bar
  std::vector<Rgb> track_colors;  // one per track of the options
  std::size_t nodes = 0;          // nodes of the floor's grid
  std::size_t nodes_without_value = 0;
  double render_s = 0.0;  // wall time of RenderHeatmap (s)

  Rgb At(int x, int y) const {
    const std::size_t k = 3 * (static_cast<std::size_t>(y) * width_px + x);
    return {rgb[k], rgb[k + 1], rgb[k + 2]};
  }
  // ENU east/north (m) of the centre of pixel (x, y); any pixel, also
  // outside the frame.
  Eigen::Vector2d PixelCenter(int x, int y) const;
  // Continuous pixel coordinates of an ENU position: the centre of pixel
  // (x, y) is (x, y).
  Eigen::Vector2d ToPixel(const Eigen::Vector2d& p_en_m) const;
  // The world file in the site's ENU metres.
  WorldFile WorldFileEnu() const;
  // The world file in degrees (X = longitude, Y = latitude, WGS84): the
  // affine map through the geodetic positions of three image corners at the
  // floor's height `height_m` (ENU up). Over a building the deviation from
  // the exact (curved) mapping is far below a pixel.
  WorldFile WorldFileDegrees(const LocalEnu& enu, double height_m) const;
};

// Renders one layer of a floor. Throws InputError when the floor has no such
// layer (or, with draw_arrows, no F_E_uT/F_N_uT) or the options are invalid
// (HeatmapOptions::Validate). A layer without any value renders all grey.
Heatmap RenderHeatmap(const FloorMap& floor, HeatmapLayer layer, const HeatmapOptions& options);

// zlib level of the PNG: kPngFast is OpenCV's default (level 1 with the
// run-length strategy: a heatmap's rows are long runs), about twice as fast
// as level 1 with the default strategy and 1.5x larger; 9 is the smallest
// (for pictures kept in a repository).
inline constexpr int kPngFast = -1;

// The PNG bytes of a heatmap (png_level kPngFast or 0..9); RuntimeError if
// the encoder fails.
std::vector<std::uint8_t> EncodePng(const Heatmap& heatmap, int png_level = kPngFast);

struct HeatmapWriteOptions {
  // With the site's ENU frame, also the world file in degrees.
  const LocalEnu* enu = nullptr;
  double height_m = 0.0;  // ENU up of the floor, for the degrees
  int png_level = kPngFast;
};

struct HeatmapFiles {
  std::string png;        // the PNG
  std::string world;      // beside it: same stem, .pgw (ENU metres)
  std::string world_deg;  // with degrees: stem + ".wgs84.pgw"; else empty
  double encode_s = 0.0;  // wall time of the PNG encoding (s)
  std::size_t png_bytes = 0;
};

// Writes the PNG and its world file; `png_path` must end in ".png"
// (InputError otherwise). With options.enu, also the degrees world file. Each
// file is written to PATH.tmp and renamed, the PNG last, so that no
// half-written file is left under the final names; RuntimeError (and the
// temporary files removed) when a file cannot be written.
HeatmapFiles WriteHeatmap(const Heatmap& heatmap, const std::string& png_path,
                          const HeatmapWriteOptions& options = {});

}  // namespace magmap
