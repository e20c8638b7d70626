// Heatmap rendering with OpenCV (core, imgproc, imgcodecs): layout of the
// figure, the upsampled raster, the overlays and the legend, PNG encoding
// and the world files. Geometry and colour limits are defined in heatmap.h.
//
// OpenCV draws into a cv::Mat that wraps Heatmap::rgb, so the channels are
// in R, G, B order throughout (cv::Scalar(r, g, b)); the encoder converts to
// OpenCV's B, G, R just before writing the PNG.
#include "magmap/mapper/heatmap.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

// ---- layers ------------------------------------------------------------------

const std::vector<HeatmapLayerInfo>& LayerTable() {
  static const std::vector<HeatmapLayerInfo> table = {
      {HeatmapLayer::kDeviation, "deviation", layer::kDeviation, "compass deviation",
       "deviation (\xC2\xB0)", true},
      {HeatmapLayer::kIntensity, "intensity", layer::kIntensity, "field intensity |F|",
       "intensity (\xC2\xB5T)", false},
      {HeatmapLayer::kAnomaly, "anomaly", layer::kAnomaly, "intensity anomaly |F| - |F_WMM|",
       "anomaly (\xC2\xB5T)", true},
      {HeatmapLayer::kInclination, "inclination", layer::kInclination, "inclination",
       "inclination (\xC2\xB0)", false},
      {HeatmapLayer::kUncertainty, "uncertainty", layer::kSigmaDeviation,
       "deviation uncertainty (1 sigma)", "uncertainty (\xC2\xB0)", false},
      {HeatmapLayer::kCoverage, "coverage", layer::kCoverage, "distance to the nearest sample",
       "coverage (m)", false},
  };
  return table;
}

// ---- colours and fonts -------------------------------------------------------

cv::Scalar Color(const Rgb& c) { return cv::Scalar(c.r, c.g, c.b); }

const Rgb kInk{33, 33, 33};         // text, frame, ticks
const Rgb kMutedInk{90, 90, 90};    // subtitle
const Rgb kWhite{255, 255, 255};
// Tracks: black first (reads on both colour maps), then hues away from
// both maps' ends; every track has a white casing.
const Rgb kTrackPalette[] = {{0, 0, 0}, {230, 0, 200}, {255, 140, 0}, {0, 200, 255},
                             {120, 255, 60}, {140, 70, 20}};

struct Font {
  int face = cv::FONT_HERSHEY_SIMPLEX;
  double scale = 0.5;
  int thickness = 1;
};

// The Hershey fonts are ASCII only; the two non-ASCII characters of the
// units are drawn by hand: U+00B0 (degree: a small ring at cap height) and
// U+00B5 (micro: a 'u' with a descender on its left stem). Other non-ASCII
// characters become '?'.
enum class Glyph { kAscii, kDegree, kMicro };
struct Run {
  Glyph glyph;
  std::string text;
};

std::vector<Run> SplitRuns(const std::string& utf8) {
  std::vector<Run> runs;
  auto ascii = [&runs](char c) {
    if (runs.empty() || runs.back().glyph != Glyph::kAscii) runs.push_back({Glyph::kAscii, ""});
    runs.back().text.push_back(c);
  };
  for (std::size_t k = 0; k < utf8.size(); ++k) {
    const unsigned char c = static_cast<unsigned char>(utf8[k]);
    if (c < 0x80) {
      ascii(static_cast<char>(c));
    } else if (c == 0xC2 && k + 1 < utf8.size() &&
               (static_cast<unsigned char>(utf8[k + 1]) == 0xB0 ||
                static_cast<unsigned char>(utf8[k + 1]) == 0xB5)) {
      runs.push_back(
          {static_cast<unsigned char>(utf8[k + 1]) == 0xB0 ? Glyph::kDegree : Glyph::kMicro, ""});
      ++k;
    } else {
      // Skip the continuation bytes of one multi-byte character.
      while (k + 1 < utf8.size() && (static_cast<unsigned char>(utf8[k + 1]) & 0xC0) == 0x80) ++k;
      ascii('?');
    }
  }
  return runs;
}

int CapHeight(const Font& f) {
  int baseline = 0;
  return cv::getTextSize("H", f.face, f.scale, f.thickness, &baseline).height;
}

int AsciiWidth(const std::string& s, const Font& f) {
  int baseline = 0;
  return cv::getTextSize(s, f.face, f.scale, f.thickness, &baseline).width;
}

int DegreeRadius(const Font& f) { return std::max(2, static_cast<int>(std::lround(0.2 * CapHeight(f)))); }

int TextWidth(const std::string& utf8, const Font& f) {
  int w = 0;
  for (const Run& r : SplitRuns(utf8)) {
    if (r.glyph == Glyph::kAscii) w += AsciiWidth(r.text, f);
    if (r.glyph == Glyph::kDegree) w += 2 * DegreeRadius(f) + 2 * f.thickness + 1;
    if (r.glyph == Glyph::kMicro) w += AsciiWidth("u", f);
  }
  return w;
}

// Draws text with its baseline starting at `org`.
void DrawText(cv::Mat& img, const std::string& utf8, cv::Point org, const Font& f, const Rgb& c) {
  const int cap = CapHeight(f);
  int x = org.x;
  for (const Run& r : SplitRuns(utf8)) {
    if (r.glyph == Glyph::kAscii) {
      cv::putText(img, r.text, {x, org.y}, f.face, f.scale, Color(c), f.thickness, cv::LINE_AA);
      x += AsciiWidth(r.text, f);
    } else if (r.glyph == Glyph::kDegree) {
      const int rad = DegreeRadius(f);
      cv::circle(img, {x + rad + f.thickness, org.y - cap + rad}, rad, Color(c), f.thickness,
                 cv::LINE_AA);
      x += 2 * rad + 2 * f.thickness + 1;
    } else {
      const int w = AsciiWidth("u", f);
      cv::putText(img, "u", {x, org.y}, f.face, f.scale, Color(c), f.thickness, cv::LINE_AA);
      // The 'u' glyph's left stem sits at about 0.22 of its advance.
      const int stem_x = x + static_cast<int>(std::lround(0.22 * w));
      cv::line(img, {stem_x, org.y - cap / 3}, {stem_x, org.y + cap / 3}, Color(c), f.thickness,
               cv::LINE_AA);
      x += w;
    }
  }
}

// The font shrunk (down to 70 %) so that the text fits in max_w pixels; the
// text cut with "..." when even that is too wide.
std::string FitText(const std::string& utf8, int max_w, Font* f) {
  const double scale0 = f->scale;
  while (TextWidth(utf8, *f) > max_w && f->scale > 0.7 * scale0) f->scale *= 0.95;
  if (TextWidth(utf8, *f) <= max_w) return utf8;
  std::string s = utf8;
  while (!s.empty() && TextWidth(s + "...", *f) > max_w) {
    s.pop_back();
    while (!s.empty() && (static_cast<unsigned char>(s.back()) & 0xC0) == 0x80) s.pop_back();
    if (!s.empty() && static_cast<unsigned char>(s.back()) >= 0xC0) s.pop_back();
  }
  return s + "...";
}

// ---- numbers -----------------------------------------------------------------

// The "nice" step (1, 2, 2.5 or 5 times a power of ten) nearest above `raw`.
double NiceStep(double raw) {
  if (!(raw > 0.0) || !std::isfinite(raw)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= raw * (1.0 - 1e-9)) return m * p;
  return 10.0 * p;
}

// The largest 1, 2 or 5 times a power of ten not above `limit` (scale bars).
double RoundLengthBelow(double limit) {
  if (!(limit > 0.0) || !std::isfinite(limit)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(limit)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= limit * (1.0 + 1e-9)) return m * p;
  return p;
}

// Decimals needed to print multiples of `step` exactly (at most 6).
int DecimalsFor(double step) {
  for (int d = 0; d < 6; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (std::fabs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) return d;
  }
  return 6;
}

std::string FormatNumber(double v, int decimals) {
  if (std::fabs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0.0;  // no "-0"
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Multiples of `step` within [lo, hi] (with a tolerance of 1e-9 steps).
std::vector<double> Ticks(double lo, double hi, double step) {
  std::vector<double> t;
  const double k0 = std::ceil(lo / step - 1e-9);
  const double k1 = std::floor(hi / step + 1e-9);
  for (double k = k0; k <= k1 && t.size() < 1000; k += 1.0) t.push_back(k * step);
  return t;
}

// The q-th percentile (0..100) of v by nearest rank; v is reordered.
double Percentile(std::vector<double>* v, double q) {
  if (v->empty()) return NAN;
  const double rank = q / 100.0 * static_cast<double>(v->size() - 1);
  const std::size_t k = std::min(v->size() - 1, static_cast<std::size_t>(std::lround(rank)));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

// The shortest decimal text that reads back to the same double.
std::string ExactDouble(double v) {
  char buf[64];
  for (int p = 15; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// ---- colour limits -----------------------------------------------------------

struct Limits {
  double lo = 0.0, hi = 1.0;
  bool below = false, above = false;  // values beyond the limits exist
};

Limits ColourLimits(const HeatmapLayerInfo& info, const std::vector<double>& values,
                    const HeatmapOptions& opt) {
  std::vector<double> finite;
  finite.reserve(values.size());
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    finite.push_back(info.is_signed ? std::fabs(v) : v);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  Limits l;
  if (opt.range) {
    l.lo = opt.range->first;
    l.hi = opt.range->second;
  } else if (finite.empty()) {
    l.lo = info.is_signed ? -1.0 : 0.0;
    l.hi = 1.0;
  } else if (info.is_signed) {
    double lim = Percentile(&finite, opt.clip_percentile);
    // A layer that is zero almost everywhere: fall back to the largest
    // magnitude, and to 1 unit when it is zero throughout.
    if (!(lim > 0.0)) lim = std::max(std::fabs(vmin), std::fabs(vmax));
    if (!(lim > 0.0)) lim = 1.0;
    l.lo = -lim;
    l.hi = lim;
  } else {
    l.hi = Percentile(&finite, opt.clip_percentile);
    l.lo = info.layer == HeatmapLayer::kCoverage ? std::min(0.0, vmin)
                                                 : Percentile(&finite, 100.0 - opt.clip_percentile);
    if (!(l.hi > l.lo)) {  // a constant layer: a unit-wide band around it
      l.lo -= 0.5;
      l.hi += 0.5;
    }
  }
  if (!finite.empty()) {
    l.below = vmin < l.lo;
    l.above = vmax > l.hi;
  }
  return l;
}

// ---- layout ------------------------------------------------------------------

struct Layout {
  double u = 1.0;  // size unit: 1 for an image of 850 pixels on its short side
  Font title, subtitle, label, tick;
  int pad = 0;       // outer padding
  int gap = 0;       // between elements
  int tick_len = 0;  // axis ticks (outward)
  int line = 1;      // thin line thickness
  int top = 0, bottom = 0, left = 0, right = 0;  // margins around the frame
  double east_step_m = 1.0, north_step_m = 1.0;  // axis tick spacing
  int east_decimals = 0, north_decimals = 0;
};

int Px(double v) { return static_cast<int>(std::lround(v)); }

Layout MakeLayout(int width_px, int height_px) {
  Layout L;
  L.u = std::max(0.6, std::min(width_px, height_px) / 850.0);
  const int th = std::max(1, Px(L.u));
  L.title = {cv::FONT_HERSHEY_DUPLEX, 0.85 * L.u, std::max(1, Px(1.2 * L.u))};
  L.subtitle = {cv::FONT_HERSHEY_SIMPLEX, 0.55 * L.u, th};
  L.label = {cv::FONT_HERSHEY_SIMPLEX, 0.55 * L.u, th};
  L.tick = {cv::FONT_HERSHEY_SIMPLEX, 0.48 * L.u, th};
  L.pad = Px(18 * L.u);
  L.gap = Px(9 * L.u);
  L.tick_len = Px(7 * L.u);
  L.line = th;
  return L;
}

// The axis step giving about one tick per `spacing_px` along `length_px`.
double AxisStep(double length_m, int length_px, double spacing_px) {
  return NiceStep(length_m / std::max(1.0, length_px / spacing_px));
}

// ---- the figure --------------------------------------------------------------

struct Figure {
  cv::Mat img;  // wraps Heatmap::rgb
  Heatmap* h = nullptr;
  Layout L;
};

void DrawRaster(Figure& fig, const FloorMap& floor, const MapLayer& layer,
                const std::array<Rgb, 256>& lut) {
  Heatmap& h = *fig.h;
  const GridSpec& g = floor.grid;
  // The layer as an image, north up: image row r holds grid row ny-1-r.
  cv::Mat src(g.ny, g.nx, CV_32F);
  for (int j = 0; j < g.ny; ++j) {
    float* row = src.ptr<float>(g.ny - 1 - j);
    const double* vals = layer.values.data() + g.Index(0, j);
    for (int i = 0; i < g.nx; ++i) row[i] = static_cast<float>(vals[i]);
  }
  // cv::resize maps output pixel centres to x_src = (x + 1/2) nx / W - 1/2,
  // the cell-centred geometry of heatmap.h, clamped at the border, and its
  // INTER_LINEAR is the site map's bilinear model; a NaN corner makes the
  // pixel NaN, as FloorMap::Lookup does. Shrinking uses INTER_AREA (the mean
  // over each pixel's footprint) to avoid aliasing.
  const bool shrink = h.map_px.width < g.nx && h.map_px.height < g.ny;
  cv::Mat up;
  cv::resize(src, up, cv::Size(h.map_px.width, h.map_px.height), 0, 0,
             shrink ? cv::INTER_AREA : cv::INTER_LINEAR);

  const double lo = h.lo, scale = 255.0 / (h.hi - h.lo);
  const int hatch_period = std::max(6, Px(11 * fig.L.u));
  const int hatch_width = std::max(1, Px(1.5 * fig.L.u));
  for (int y = 0; y < h.map_px.height; ++y) {
    const float* v = up.ptr<float>(y);
    std::uint8_t* out = fig.img.ptr<std::uint8_t>(h.map_px.y + y) + 3 * h.map_px.x;
    const int diag0 = h.map_px.x + h.map_px.y + y;
    for (int x = 0; x < h.map_px.width; ++x, out += 3) {
      Rgb c;
      if (std::isnan(v[x])) {
        c = (diag0 + x) % hatch_period < hatch_width ? kNoDataHatchRgb : kNoDataRgb;
      } else {
        const double t = (v[x] - lo) * scale + 0.5;
        const int k = !(t > 0.0) ? 0 : (t >= 255.0 ? 255 : static_cast<int>(t));  // NaN: 0
        c = lut[k];
      }
      out[0] = c.r;
      out[1] = c.g;
      out[2] = c.b;
    }
  }
}

// Arrows of the horizontal field on a lattice over the frame, centred on
// their lattice point, length proportional to |F_H| relative to the floor's
// median |F_H| (capped at 1.5 times), so a weakened field shows short arrows.
void DrawArrows(Figure& fig, const FloorMap& floor) {
  Heatmap& h = *fig.h;
  const MapLayer* fe = floor.FindLayer(layer::kFieldEast);
  const MapLayer* fn = floor.FindLayer(layer::kFieldNorth);
  std::vector<double> mags;
  const std::size_t n = fe->values.size();
  const std::size_t stride = std::max<std::size_t>(1, n / 100000);  // a sample is enough
  for (std::size_t k = 0; k < n; k += stride) {
    const double m = std::hypot(fe->values[k], fn->values[k]);
    if (std::isfinite(m)) mags.push_back(m);
  }
  const double ref = Percentile(&mags, 50.0);
  if (!(ref > 0.0)) return;
  const double step_px = std::max(std::max(h.map_px.width, h.map_px.height) / 22.0, 24.0 * fig.L.u);
  cv::Mat roi = fig.img(cv::Rect(h.map_px.x, h.map_px.y, h.map_px.width, h.map_px.height));
  const int th = std::max(1, Px(1.1 * fig.L.u));
  const int halo = th + 2 * std::max(1, Px(0.7 * fig.L.u));
  for (double py = step_px / 2; py < h.map_px.height; py += step_px) {
    for (double px = step_px / 2; px < h.map_px.width; px += step_px) {
      const Eigen::Vector2d p = h.PixelCenter(Px(px) + h.map_px.x, Px(py) + h.map_px.y);
      const BilinearWeights w = ComputeBilinearWeights(floor.grid, p);
      const double e = ApplyBilinear(w, fe->values).value;
      const double nn = ApplyBilinear(w, fn->values).value;
      const double m = std::hypot(e, nn);
      if (!std::isfinite(m) || !(m > 0.0)) continue;
      const double len = 0.7 * step_px * std::min(m / ref, 1.5);
      // Image x grows east, image y grows south.
      const double dx = 0.5 * len * e / m, dy = -0.5 * len * nn / m;
      const cv::Point a(Px(px - dx), Px(py - dy)), b(Px(px + dx), Px(py + dy));
      // The head is a fixed fraction of the lattice step, not of the arrow,
      // so short arrows keep a readable head.
      const double tip = std::min(0.45, 0.2 * step_px / std::max(len, 1.0));
      cv::arrowedLine(roi, a, b, Color(kWhite), halo, cv::LINE_AA, 0, tip);
      cv::arrowedLine(roi, a, b, Color(kInk), th, cv::LINE_AA, 0, tip);
    }
  }
}

// Sub-pixel points for cv::polylines (4 fractional bits).
constexpr int kShift = 4;
cv::Point SubPixel(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * (1 << kShift))),
          static_cast<int>(std::lround(p.y() * (1 << kShift)))};
}

void DrawTracks(Figure& fig, const std::vector<HeatmapTrack>& tracks) {
  Heatmap& h = *fig.h;
  cv::Mat roi = fig.img(cv::Rect(h.map_px.x, h.map_px.y, h.map_px.width, h.map_px.height));
  const int th = std::max(2, Px(2.2 * fig.L.u));
  const int casing = th + 2 * std::max(1, Px(1.0 * fig.L.u));
  const Eigen::Vector2d origin(h.map_px.x, h.map_px.y);
  for (std::size_t t = 0; t < tracks.size(); ++t) {
    const Rgb color = h.track_colors[t];
    // Polylines between the breaks (NaN points), in frame pixels.
    std::vector<std::vector<cv::Point>> parts(1);
    for (const Eigen::Vector2d& p : tracks[t].points_en_m) {
      if (!p.allFinite()) {
        if (!parts.back().empty()) parts.emplace_back();
        continue;
      }
      parts.back().push_back(SubPixel(h.ToPixel(p) - origin));
    }
    cv::polylines(roi, parts, false, Color(kWhite), casing, cv::LINE_AA, kShift);
    cv::polylines(roi, parts, false, Color(color), th, cv::LINE_AA, kShift);
    // The start: a dot in the track's colour with a white ring.
    for (const auto& part : parts) {
      if (part.empty()) continue;
      cv::circle(roi, part.front(), (casing + th) << (kShift - 1), Color(kWhite), -1, cv::LINE_AA,
                 kShift);
      cv::circle(roi, part.front(), th << kShift, Color(color), -1, cv::LINE_AA, kShift);
      break;
    }
  }
}

// The current markers: a white-cased ring in ink with a dot (upward) or a
// cross (downward) inside, the label to its right on a white halo.
void DrawCurrents(Figure& fig, const std::vector<HeatmapCurrentMarker>& currents) {
  Heatmap& h = *fig.h;
  const Layout& L = fig.L;
  cv::Mat roi = fig.img(cv::Rect(h.map_px.x, h.map_px.y, h.map_px.width, h.map_px.height));
  const Eigen::Vector2d origin(h.map_px.x, h.map_px.y);
  const int r = std::max(5, Px(8 * L.u));
  const int th = std::max(1, Px(1.6 * L.u));
  const int casing = th + 2 * std::max(1, Px(1.0 * L.u));
  for (const HeatmapCurrentMarker& m : currents) {
    if (!m.at_en_m.allFinite()) continue;
    const Eigen::Vector2d p = h.ToPixel(m.at_en_m) - origin;
    if (!(p.x() >= 0.0 && p.y() >= 0.0 && p.x() < h.map_px.width && p.y() < h.map_px.height)) continue;
    const cv::Point c = SubPixel(p);
    cv::circle(roi, c, (r + casing / 2) << kShift, Color(kWhite), -1, cv::LINE_AA, kShift);
    cv::circle(roi, c, r << kShift, Color(kInk), th, cv::LINE_AA, kShift);
    if (m.current_A > 0.0) {
      cv::circle(roi, c, std::max(1, r / 3) << kShift, Color(kInk), -1, cv::LINE_AA, kShift);
    } else if (m.current_A < 0.0) {
      const int d = static_cast<int>(std::lround(0.6 * r)) << kShift;
      cv::line(roi, {c.x - d, c.y - d}, {c.x + d, c.y + d}, Color(kInk), th, cv::LINE_AA, kShift);
      cv::line(roi, {c.x - d, c.y + d}, {c.x + d, c.y - d}, Color(kInk), th, cv::LINE_AA, kShift);
    }
    if (m.label.empty()) continue;
    // In the frame's pixels, right of the ring, or left of it where the
    // frame ends first (what still runs past the frame is cut there).
    const int w = TextWidth(m.label, L.tick);
    int x = Px(p.x()) + r + L.gap / 2;
    if (x + w > h.map_px.width) x = std::max(0, Px(p.x()) - r - L.gap / 2 - w);
    const cv::Point org(x, Px(p.y()) + CapHeight(L.tick) / 2);
    Font halo = L.tick;
    halo.thickness += 2 * std::max(1, Px(1.2 * L.u));
    DrawText(roi, m.label, org, halo, kWhite);
    DrawText(roi, m.label, org, L.tick, kInk);
  }
}

void DrawFrameAndAxes(Figure& fig) {
  Heatmap& h = *fig.h;
  const Layout& L = fig.L;
  const PixelRect& m = h.map_px;
  cv::rectangle(fig.img, {m.x - L.line, m.y - L.line}, {m.x + m.width, m.y + m.height},
                Color(kInk), L.line);
  const int cap = CapHeight(L.tick);
  // East axis, along the bottom.
  const double east_m = h.west_m + m.width * h.px_east_m;
  for (double e : Ticks(h.west_m, east_m, L.east_step_m)) {
    const int x = Px(h.ToPixel({e, 0.0}).x());
    const int y0 = m.y + m.height + L.line;
    cv::line(fig.img, {x, y0}, {x, y0 + L.tick_len}, Color(kInk), L.line);
    const std::string s = FormatNumber(e, L.east_decimals);
    const int w = TextWidth(s, L.tick);
    if (x - w / 2 < 0 || x + w / 2 >= h.width_px) continue;
    DrawText(fig.img, s, {x - w / 2, y0 + L.tick_len + L.gap / 2 + cap}, L.tick, kInk);
  }
  // North axis, along the left.
  const double south_m = h.north_m - m.height * h.px_north_m;
  for (double nn : Ticks(south_m, h.north_m, L.north_step_m)) {
    const int y = Px(h.ToPixel({0.0, nn}).y());
    const int x0 = m.x - L.line - 1;
    cv::line(fig.img, {x0 - L.tick_len, y}, {x0, y}, Color(kInk), L.line);
    const std::string s = FormatNumber(nn, L.north_decimals);
    const int w = TextWidth(s, L.tick);
    DrawText(fig.img, s, {x0 - L.tick_len - L.gap / 2 - w, y + cap / 2}, L.tick, kInk);
  }
  // Axis titles: east centred below the ticks, north above the left ticks.
  const int label_cap = CapHeight(L.label);
  const std::string east_title = "east (m)";
  DrawText(fig.img, east_title,
           {m.x + m.width / 2 - TextWidth(east_title, L.label) / 2,
            m.y + m.height + L.tick_len + L.gap / 2 + cap + L.gap + label_cap + L.gap / 2},
           L.label, kInk);
  const std::string north_title = "north (m)";
  DrawText(fig.img, north_title, {std::max(0, m.x - L.left + L.pad / 2), m.y - L.gap}, L.label,
           kInk);
}

// A north arrow: "N" above a split arrowhead (left half dark, right half
// white, both outlined), centred on x.
void DrawNorthArrow(Figure& fig, int cx, int top) {
  const Layout& L = fig.L;
  const int half_w = Px(13 * L.u), height = Px(46 * L.u);
  const int letter_cap = CapHeight(L.label);
  const std::string n = "N";
  DrawText(fig.img, n, {cx - TextWidth(n, L.label) / 2, top + letter_cap}, L.label, kInk);
  const int tip = top + letter_cap + L.gap;
  const cv::Point apex(cx, tip), base_l(cx - half_w, tip + height), base_r(cx + half_w, tip + height),
      notch(cx, tip + height - Px(12 * L.u));
  std::vector<cv::Point> left = {apex, base_l, notch}, right = {apex, notch, base_r};
  cv::fillConvexPoly(fig.img, left, Color(kInk), cv::LINE_AA);
  cv::fillConvexPoly(fig.img, right, Color(kWhite), cv::LINE_AA);
  std::vector<std::vector<cv::Point>> outline = {{apex, base_l, notch, base_r}};
  cv::polylines(fig.img, outline, true, Color(kInk), L.line, cv::LINE_AA);
}

int NorthArrowHeight(const Layout& L) {
  return CapHeight(L.label) + L.gap + Px(46 * L.u);
}

struct ColorbarGeometry {
  int x = 0, top = 0, width = 0, height = 0;
};

// About one tick per 60 units of bar height, and at least two ticks.
double ColorbarStep(const Heatmap& h, const Layout& L, int bar_height) {
  double n = std::max(2.0, bar_height / (60.0 * L.u));
  double step = NiceStep((h.hi - h.lo) / n);
  for (int k = 0; k < 8 && Ticks(h.lo, h.hi, step).size() < 2; ++k) step = NiceStep((h.hi - h.lo) / (n += 1.0));
  return step;
}

void DrawColorbar(Figure& fig, const HeatmapLayerInfo& info, const Limits& lim,
                  const ColorbarGeometry& cb) {
  Heatmap& h = *fig.h;
  const Layout& L = fig.L;
  const int ext = Px(0.8 * cb.width);
  DrawText(fig.img, info.legend, {cb.x, cb.top - (lim.above ? ext : 0) - L.gap - L.tick_len}, L.label,
           kInk);
  // The ramp, one colour per row straight from the colour map.
  for (int r = 0; r < cb.height; ++r) {
    const double t = 1.0 - (r + 0.5) / cb.height;
    const Rgb c = ColormapColor(h.colormap, t);
    cv::line(fig.img, {cb.x, cb.top + r}, {cb.x + cb.width - 1, cb.top + r}, Color(c), 1);
  }
  h.colorbar_px = {cb.x, cb.top, cb.width, cb.height};
  // Pointed ends where values lie beyond the limits (matplotlib's "extend").
  const cv::Point tl(cb.x, cb.top), tr(cb.x + cb.width - 1, cb.top);
  const cv::Point bl(cb.x, cb.top + cb.height - 1), br(cb.x + cb.width - 1, cb.top + cb.height - 1);
  std::vector<cv::Point> outline;
  outline.push_back(bl);
  outline.push_back(tl - cv::Point(0, 1));
  if (lim.above) {
    std::vector<cv::Point> tri = {tl - cv::Point(0, 1), tr - cv::Point(0, 1),
                                  {cb.x + cb.width / 2, cb.top - 1 - ext}};
    cv::fillConvexPoly(fig.img, tri, Color(ColormapColor(h.colormap, 1.0)), cv::LINE_AA);
    outline.push_back({cb.x + cb.width / 2, cb.top - 1 - ext});
  }
  outline.push_back(tr - cv::Point(0, 1));
  outline.push_back(br + cv::Point(0, 1));
  if (lim.below) {
    std::vector<cv::Point> tri = {bl + cv::Point(0, 1), br + cv::Point(0, 1),
                                  {cb.x + cb.width / 2, cb.top + cb.height + ext}};
    cv::fillConvexPoly(fig.img, tri, Color(ColormapColor(h.colormap, 0.0)), cv::LINE_AA);
    outline.push_back({cb.x + cb.width / 2, cb.top + cb.height + ext});
  }
  outline.push_back(bl + cv::Point(0, 1));
  std::vector<std::vector<cv::Point>> poly = {outline};
  cv::polylines(fig.img, poly, true, Color(kInk), L.line, cv::LINE_AA);
  // Ticks and labels on the right.
  const double step = ColorbarStep(h, L, cb.height);
  const int decimals = DecimalsFor(step);
  const int cap = CapHeight(L.tick);
  for (double v : Ticks(h.lo, h.hi, step)) {
    const int y = cb.top + Px((h.hi - v) / (h.hi - h.lo) * (cb.height - 1));
    const int x0 = cb.x + cb.width + L.line;
    cv::line(fig.img, {x0, y}, {x0 + L.tick_len, y}, Color(kInk), L.line);
    DrawText(fig.img, FormatNumber(v, decimals), {x0 + L.tick_len + L.gap / 2, y + cap / 2}, L.tick,
             kInk);
  }
}

int ColorbarLabelWidth(const Heatmap& h, const Layout& L, int bar_height) {
  const double step = ColorbarStep(h, L, bar_height);
  const int decimals = DecimalsFor(step);
  int w = 0;
  for (double v : Ticks(h.lo, h.hi, step)) w = std::max(w, TextWidth(FormatNumber(v, decimals), L.tick));
  return w;
}

// The scale bar: four segments alternately dark and white, "0", the middle
// and the length with its unit below; left end at x, bar top at y.
void DrawScaleBar(Figure& fig, int x, int y) {
  Heatmap& h = *fig.h;
  const Layout& L = fig.L;
  const double len_px = h.scale_bar_m / h.px_east_m;
  const int bar_h = Px(7 * L.u);
  for (int s = 0; s < 4; ++s) {
    const int x0 = x + Px(s * len_px / 4), x1 = x + Px((s + 1) * len_px / 4);
    cv::rectangle(fig.img, {x0, y}, {x1, y + bar_h}, Color(s % 2 == 0 ? kInk : kWhite), -1);
  }
  cv::rectangle(fig.img, {x, y}, {x + Px(len_px), y + bar_h}, Color(kInk), L.line);
  const int cap = CapHeight(L.tick);
  const int decimals = DecimalsFor(h.scale_bar_m / 2);
  const std::string mid = FormatNumber(h.scale_bar_m / 2, decimals);
  const std::string end = FormatNumber(h.scale_bar_m, decimals) + " m";
  const int ty = y + bar_h + L.gap / 2 + cap;
  DrawText(fig.img, "0", {x - TextWidth("0", L.tick) / 2, ty}, L.tick, kInk);
  // The middle label only where it clears the "0" and the length.
  if (len_px / 2 > TextWidth(mid, L.tick) / 2 + TextWidth(end, L.tick) / 2 + L.gap)
    DrawText(fig.img, mid, {x + Px(len_px / 2) - TextWidth(mid, L.tick) / 2, ty}, L.tick, kInk);
  DrawText(fig.img, end, {x + Px(len_px) - TextWidth(FormatNumber(h.scale_bar_m, decimals), L.tick) / 2, ty},
           L.tick, kInk);
}

int ScaleBarHeight(const Layout& L) { return Px(7 * L.u) + L.gap / 2 + CapHeight(L.tick) + L.gap / 2; }

std::string TrackLabel(const std::vector<HeatmapTrack>& tracks, std::size_t t) {
  std::string s = tracks[t].label.empty() ? "track " + std::to_string(t + 1) : tracks[t].label;
  constexpr std::size_t kMaxChars = 28;
  if (s.size() > kMaxChars) s = s.substr(0, kMaxChars - 3) + "...";
  return s;
}

// The track legend: a short line in each track's colour and its label, in
// one row starting at x (wrapping below when the row is full).
void DrawTrackLegend(Figure& fig, const std::vector<HeatmapTrack>& tracks, int x, int y,
                     int x_max) {
  Heatmap& h = *fig.h;
  const Layout& L = fig.L;
  const int cap = CapHeight(L.tick);
  const int sample = Px(26 * L.u);
  const int th = std::max(2, Px(2.2 * L.u));
  int cx = x, cy = y + cap;
  for (std::size_t t = 0; t < tracks.size(); ++t) {
    const std::string s = TrackLabel(tracks, t);
    const int w = sample + L.gap + TextWidth(s, L.tick) + 2 * L.gap;
    if (cx > x && cx + w > x_max) {
      cx = x;
      cy += cap + L.gap;
    }
    cv::line(fig.img, {cx, cy - cap / 2}, {cx + sample, cy - cap / 2}, Color(h.track_colors[t]), th,
             cv::LINE_AA);
    DrawText(fig.img, s, {cx + sample + L.gap, cy}, L.tick, kInk);
    cx += w;
  }
}

}  // namespace

// ---- public ------------------------------------------------------------------

const std::vector<HeatmapLayerInfo>& HeatmapLayers() { return LayerTable(); }

const HeatmapLayerInfo& GetHeatmapLayerInfo(HeatmapLayer layer) {
  for (const HeatmapLayerInfo& info : LayerTable())
    if (info.layer == layer) return info;
  MAGMAP_CHECK(false, "unknown heatmap layer");
  return LayerTable().front();
}

HeatmapLayer ParseHeatmapLayer(const std::string& text, const std::string& field) {
  std::string valid;
  for (const HeatmapLayerInfo& info : LayerTable()) {
    if (text == info.key) return info.layer;
    valid += (valid.empty() ? "" : ", ") + std::string(info.key);
  }
  throw InputError("", 0, field, "unknown layer '" + text + "' (valid: " + valid + ")");
}

void HeatmapOptions::Validate() const {
  if (width_px < kMinSizePx || height_px < kMinSizePx || width_px > kMaxSizePx ||
      height_px > kMaxSizePx ||
      static_cast<double>(width_px) * static_cast<double>(height_px) > kMaxPixels)
    throw InputError("", 0, "--size",
                     "the image size must be " + std::to_string(kMinSizePx) + " to " +
                         std::to_string(kMaxSizePx) + " pixels per side and at most " +
                         ExactDouble(kMaxPixels / 1e6) + " megapixels");
  if (!(clip_percentile > 50.0 && clip_percentile <= 100.0))
    throw InputError("", 0, "clip_percentile", "the clip percentile must be in (50, 100]");
  // Bounded: the layers' values (uT, deg, m) are far inside 1e9, and a
  // range of 1e50 had overflowed the float colour index (a crash).
  constexpr double kMaxRangeAbs = 1e9, kMinRangeWidth = 1e-6;
  if (range && !(std::isfinite(range->first) && std::isfinite(range->second) &&
                 range->second - range->first >= kMinRangeWidth && std::fabs(range->first) <= kMaxRangeAbs &&
                 std::fabs(range->second) <= kMaxRangeAbs))
    throw InputError("", 0, "--range",
                     "the colour range must be two numbers LO < HI within +-1e9, at least 1e-6 apart");
}

std::string WorldFile::Text() const {
  std::string s;
  for (double v : {a, d, b, e, c, f}) s += ExactDouble(v) + "\n";
  return s;
}

Eigen::Vector2d Heatmap::PixelCenter(int x, int y) const {
  return {west_m + (x - map_px.x + 0.5) * px_east_m, north_m - (y - map_px.y + 0.5) * px_north_m};
}

Eigen::Vector2d Heatmap::ToPixel(const Eigen::Vector2d& p_en_m) const {
  return {map_px.x + (p_en_m.x() - west_m) / px_east_m - 0.5,
          map_px.y + (north_m - p_en_m.y()) / px_north_m - 0.5};
}

WorldFile Heatmap::WorldFileEnu() const {
  WorldFile w;
  w.a = px_east_m;
  w.d = 0.0;
  w.b = 0.0;
  w.e = -px_north_m;
  w.c = west_m + (0.5 - map_px.x) * px_east_m;
  w.f = north_m - (0.5 - map_px.y) * px_north_m;
  return w;
}

WorldFile Heatmap::WorldFileDegrees(const LocalEnu& enu, double height_m) const {
  auto geo = [&](int x, int y) {
    const Eigen::Vector2d p = PixelCenter(x, y);
    return enu.ToGeodetic(Eigen::Vector3d(p.x(), p.y(), height_m));
  };
  const GeodeticPoint ul = geo(0, 0), ur = geo(width_px - 1, 0), ll = geo(0, height_px - 1);
  WorldFile w;
  w.a = (ur.lon_deg - ul.lon_deg) / (width_px - 1);
  w.d = (ur.lat_deg - ul.lat_deg) / (width_px - 1);
  w.b = (ll.lon_deg - ul.lon_deg) / (height_px - 1);
  w.e = (ll.lat_deg - ul.lat_deg) / (height_px - 1);
  w.c = ul.lon_deg;
  w.f = ul.lat_deg;
  return w;
}

Heatmap RenderHeatmap(const FloorMap& floor, HeatmapLayer which, const HeatmapOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  options.Validate();
  const HeatmapLayerInfo& info = GetHeatmapLayerInfo(which);
  const GridSpec& g = floor.grid;
  MAGMAP_CHECK(g.IsValid(), "RenderHeatmap needs a valid grid");
  const MapLayer* layer = floor.FindLayer(info.map_layer);
  if (layer == nullptr)
    throw InputError("", 0, "--layer",
                     "floor " + std::to_string(floor.floor_index) + " of the map has no layer '" +
                         info.map_layer + "'");
  MAGMAP_CHECK(layer->values.size() == g.NodeCount(), "layer size does not match the grid");
  if (options.draw_arrows &&
      (floor.FindLayer(layer::kFieldEast) == nullptr || floor.FindLayer(layer::kFieldNorth) == nullptr))
    throw InputError("", 0, "--arrows",
                     "floor " + std::to_string(floor.floor_index) +
                         " of the map has no F_E_uT/F_N_uT layers for the field arrows");

  Heatmap h;
  h.width_px = options.width_px;
  h.height_px = options.height_px;
  h.layer = which;
  h.colormap = info.is_signed ? ColormapKind::kDiverging : ColormapKind::kViridis;
  h.nodes = g.NodeCount();
  for (double v : layer->values) h.nodes_without_value += std::isfinite(v) ? 0 : 1;
  const Limits lim = ColourLimits(info, layer->values, options);
  h.lo = lim.lo;
  h.hi = lim.hi;
  for (std::size_t t = 0; t < options.tracks.size(); ++t)
    h.track_colors.push_back(kTrackPalette[t % (sizeof kTrackPalette / sizeof kTrackPalette[0])]);

  // Layout: margins first (from the text sizes), then the frame fitted into
  // what is left with the grid's aspect ratio, then the whole figure centred.
  Layout L = MakeLayout(h.width_px, h.height_px);
  const double ext_e_m = g.nx * g.spacing_m, ext_n_m = g.ny * g.spacing_m;
  const double west_m = g.origin_east_m - 0.5 * g.spacing_m;
  const double north_m = g.origin_north_m + (g.ny - 0.5) * g.spacing_m;
  const int tick_cap = CapHeight(L.tick), label_cap = CapHeight(L.label);
  const bool has_subtitle = !options.subtitle.empty();
  L.top = L.pad + CapHeight(L.title) + L.gap +
          (has_subtitle ? CapHeight(L.subtitle) + L.gap : 0) + L.gap + label_cap + L.gap;
  const int legend_rows = options.tracks.empty() ? 0 : 1;
  L.bottom = L.line + L.tick_len + L.gap / 2 + tick_cap + L.gap + label_cap + L.gap +
             std::max(ScaleBarHeight(L), legend_rows * (tick_cap + L.gap)) + L.pad;
  // North tick labels: their width from a tentative step over the extent.
  const double south_m = north_m - ext_n_m;
  {
    const int avail_h = h.height_px - L.top - L.bottom;
    L.north_step_m = AxisStep(ext_n_m, avail_h, 90.0 * L.u);
    L.north_decimals = DecimalsFor(L.north_step_m);
  }
  int north_label_w = 0;
  for (double v : Ticks(south_m, north_m, L.north_step_m))
    north_label_w = std::max(north_label_w, TextWidth(FormatNumber(v, L.north_decimals), L.tick));
  L.left = L.pad + std::max(north_label_w + L.gap / 2 + L.tick_len + L.line + 1,
                            TextWidth("north (m)", L.label) / 2);
  const int bar_w = Px(24 * L.u);
  const int cb_label_w = ColorbarLabelWidth(h, L, h.height_px / 2);
  L.right = 3 * L.gap + std::max({bar_w + L.line + L.tick_len + L.gap / 2 + cb_label_w,
                                  TextWidth(info.legend, L.label), Px(30 * L.u)}) +
            L.pad;
  const int avail_w = h.width_px - L.left - L.right;
  const int avail_h = h.height_px - L.top - L.bottom;
  if (avail_w < 16 || avail_h < 16)
    throw InputError("", 0, "--size", "the image is too small for the map and its legend");
  const double m_per_px = std::max(ext_e_m / avail_w, ext_n_m / avail_h);
  h.map_px.width = std::clamp(Px(ext_e_m / m_per_px), 1, avail_w);
  h.map_px.height = std::clamp(Px(ext_n_m / m_per_px), 1, avail_h);
  h.map_px.x = L.left + (avail_w - h.map_px.width) / 2;
  h.map_px.y = L.top + (avail_h - h.map_px.height) / 2;
  h.px_east_m = ext_e_m / h.map_px.width;
  h.px_north_m = ext_n_m / h.map_px.height;
  h.west_m = west_m;
  h.north_m = north_m;
  L.east_step_m = AxisStep(ext_e_m, h.map_px.width, 110.0 * L.u);
  L.east_decimals = DecimalsFor(L.east_step_m);
  L.north_step_m = AxisStep(ext_n_m, h.map_px.height, 90.0 * L.u);
  L.north_decimals = DecimalsFor(L.north_step_m);
  h.scale_bar_m = RoundLengthBelow(0.25 * ext_e_m);

  h.rgb.assign(static_cast<std::size_t>(h.width_px) * h.height_px * 3, 255);
  Figure fig;
  fig.img = cv::Mat(h.height_px, h.width_px, CV_8UC3, h.rgb.data());
  fig.h = &h;
  fig.L = L;

  DrawRaster(fig, floor, *layer, ColormapTable(h.colormap));
  if (options.draw_arrows) DrawArrows(fig, floor);
  DrawTracks(fig, options.tracks);
  DrawCurrents(fig, options.currents);
  DrawFrameAndAxes(fig);

  // Title block above the frame, aligned with its left edge.
  const int title_x = std::max(L.pad / 2, h.map_px.x - L.left + L.pad);
  int ty = h.map_px.y - L.top + L.pad + CapHeight(L.title);
  const int title_w = h.width_px - title_x - L.pad / 2;
  Font title_font = L.title;
  const std::string title =
      FitText(options.title.empty() ? info.title : options.title, title_w, &title_font);
  DrawText(fig.img, title, {title_x, ty}, title_font, kInk);
  if (has_subtitle) {
    ty += L.gap + CapHeight(L.subtitle);
    Font sub_font = L.subtitle;
    DrawText(fig.img, FitText(options.subtitle, title_w, &sub_font), {title_x, ty}, sub_font,
             kMutedInk);
  }

  // Right panel: north arrow, then the colour bar below it.
  const int panel_x = h.map_px.x + h.map_px.width + 3 * L.gap;
  DrawNorthArrow(fig, panel_x + bar_w / 2, h.map_px.y);
  ColorbarGeometry cb;
  cb.x = panel_x;
  cb.width = bar_w;
  cb.top = h.map_px.y + NorthArrowHeight(L) + 3 * L.gap + label_cap + L.gap + L.tick_len +
           (lim.above ? Px(0.8 * bar_w) : 0);
  const int cb_bottom_limit = h.map_px.y + h.map_px.height - (lim.below ? Px(0.8 * bar_w) : 0);
  cb.height = std::min(cb_bottom_limit - cb.top, Px(0.75 * h.map_px.height));
  if (cb.height < Px(40 * L.u)) {  // a flat frame: let the bar run below it
    cb.height = Px(40 * L.u);
  }
  DrawColorbar(fig, info, lim, cb);

  // Bottom block: scale bar, then the track legend to its right.
  const int block_y = h.map_px.y + h.map_px.height + L.line + L.tick_len + L.gap / 2 + tick_cap +
                      L.gap + label_cap + L.gap;
  DrawScaleBar(fig, h.map_px.x, block_y);
  if (!options.tracks.empty()) {
    const int legend_x =
        h.map_px.x + Px(h.scale_bar_m / h.px_east_m) + TextWidth(" 0000 m", L.tick) + 3 * L.gap;
    DrawTrackLegend(fig, options.tracks, legend_x, block_y, h.width_px - L.pad);
  }
  h.render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return h;
}

std::vector<std::uint8_t> EncodePng(const Heatmap& heatmap, int png_level) {
  MAGMAP_CHECK(png_level == kPngFast || (png_level >= 0 && png_level <= 9), "bad PNG level");
  MAGMAP_CHECK(heatmap.rgb.size() == static_cast<std::size_t>(heatmap.width_px) * heatmap.height_px * 3,
               "heatmap pixel buffer of the wrong size");
  const cv::Mat rgb(heatmap.height_px, heatmap.width_px, CV_8UC3,
                    const_cast<std::uint8_t*>(heatmap.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> png;
  std::vector<int> params;
  if (png_level != kPngFast) params = {cv::IMWRITE_PNG_COMPRESSION, png_level};
  bool ok = false;
  try {
    ok = cv::imencode(".png", bgr, png, params);
  } catch (const cv::Exception& e) {
    throw RuntimeError(std::string("PNG encoding failed: ") + e.what());
  }
  if (!ok) throw RuntimeError("PNG encoding failed");
  return png;
}

namespace {

// Writes bytes to PATH.tmp; RuntimeError (the temporary removed) on
// failure. The caller renames it (CommitFiles).
std::string WriteTemporary(const std::string& path, const void* data, std::size_t size) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr)
    throw RuntimeError("cannot write '" + path + "': " + std::strerror(errno));
  const bool wrote = std::fwrite(data, 1, size, f) == size;
  const int saved = errno;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed) {
    std::remove(tmp.c_str());
    throw RuntimeError("cannot write '" + path + "': " + std::strerror(wrote ? errno : saved));
  }
  return tmp;
}

// The files of one picture (path, bytes), every one written to its
// temporary before any is renamed: a failed write (a full disk) leaves the
// earlier picture and its world files as they were, and no temporary.
// The PNG goes last, so a PNG under its final name has its world files.
// (A rename that fails after the world files' would still leave them new
// beside the old PNG; the folder check below removes the likely cause.)
struct FileBytes {
  std::string path;
  const void* data;  // not owned: the caller's text or PNG
  std::size_t size;
};

void CommitFiles(const std::vector<FileBytes>& files) {
  // A folder in a file's place would fail its rename after the others'.
  for (const FileBytes& f : files) {
    std::error_code ec;
    if (std::filesystem::is_directory(f.path, ec))
      throw RuntimeError("cannot write '" + f.path + "': it is a folder");
  }
  std::vector<std::string> tmps;
  try {
    for (const FileBytes& f : files) tmps.push_back(WriteTemporary(f.path, f.data, f.size));
  } catch (...) {
    for (const std::string& t : tmps) std::remove(t.c_str());
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i)
    if (std::rename(tmps[i].c_str(), files[i].path.c_str()) != 0) {
      const int err = errno;
      for (std::size_t j = i; j < tmps.size(); ++j) std::remove(tmps[j].c_str());
      throw RuntimeError("cannot write '" + files[i].path + "': " + std::strerror(err));
    }
}

}  // namespace

HeatmapFiles WriteHeatmap(const Heatmap& heatmap, const std::string& png_path,
                          const HeatmapWriteOptions& options) {
  const std::string ext = ".png";
  if (png_path.size() <= ext.size() ||
      png_path.compare(png_path.size() - ext.size(), ext.size(), ext) != 0)
    throw InputError("", 0, "--out", "the output file must end in .png: '" + png_path + "'");
  const std::string stem = png_path.substr(0, png_path.size() - ext.size());
  HeatmapFiles files;
  files.png = png_path;
  files.world = stem + ".pgw";
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::uint8_t> png = EncodePng(heatmap, options.png_level);
  files.encode_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  files.png_bytes = png.size();
  // The PNG is written from its own buffer (no copy of its megabytes).
  const std::string world = heatmap.WorldFileEnu().Text();
  std::vector<FileBytes> out = {{files.world, world.data(), world.size()}};
  std::string deg;
  if (options.enu != nullptr) {
    files.world_deg = stem + ".wgs84.pgw";
    deg = heatmap.WorldFileDegrees(*options.enu, options.height_m).Text();
    out.push_back({files.world_deg, deg.data(), deg.size()});
  }
  out.push_back({files.png, png.data(), png.size()});
  CommitFiles(out);
  return files;
}

}  // namespace magmap
