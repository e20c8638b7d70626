// The colour-map tables (see colormap.h for their sources).
#include "magmap/mapper/colormap.h"

#include <algorithm>
#include <cmath>

namespace magmap {
namespace {

struct RgbF {
  double r, g, b;  // sRGB in [0, 1]
};

// viridis at t = k / 32, k = 0..32, from matplotlib's _viridis_data (index
// 255 t, interpolated between the two neighbouring entries).
constexpr RgbF kViridis[] = {
    {0.267004, 0.004874, 0.329415}, {0.276987, 0.050151, 0.375542},
    {0.282302, 0.094624, 0.417024}, {0.282902, 0.135449, 0.453035},
    {0.278919, 0.174879, 0.482972}, {0.270788, 0.213324, 0.506643},
    {0.259266, 0.250672, 0.524378}, {0.245374, 0.286704, 0.536971},
    {0.230223, 0.321297, 0.545488}, {0.214836, 0.354470, 0.551027},
    {0.199995, 0.386377, 0.554533}, {0.186132, 0.417256, 0.556682},
    {0.173302, 0.447386, 0.557850}, {0.161265, 0.477036, 0.558125},
    {0.149668, 0.506440, 0.557329}, {0.138415, 0.535767, 0.555090},
    {0.128148, 0.565107, 0.550893}, {0.120875, 0.594465, 0.544158},
    {0.120325, 0.623765, 0.534308}, {0.130961, 0.652859, 0.520817},
    {0.155378, 0.681539, 0.503240}, {0.192974, 0.709556, 0.481231},
    {0.241467, 0.736626, 0.454543}, {0.298636, 0.762445, 0.423019},
    {0.362859, 0.786695, 0.386589}, {0.432985, 0.809056, 0.345271},
    {0.508094, 0.829231, 0.299221}, {0.587266, 0.846982, 0.248871},
    {0.669358, 0.862217, 0.195444}, {0.752867, 0.875089, 0.142650},
    {0.835913, 0.886110, 0.102462}, {0.916550, 0.896130, 0.100822},
    {0.993248, 0.906157, 0.143936},
};

// ColorBrewer RdBu (11 classes) reversed: #053061 ... #f7f7f7 ... #67001f.
constexpr RgbF kDiverging[] = {
    {5 / 255.0, 48 / 255.0, 97 / 255.0},     {33 / 255.0, 102 / 255.0, 172 / 255.0},
    {67 / 255.0, 147 / 255.0, 195 / 255.0},  {146 / 255.0, 197 / 255.0, 222 / 255.0},
    {209 / 255.0, 229 / 255.0, 240 / 255.0}, {247 / 255.0, 247 / 255.0, 247 / 255.0},
    {253 / 255.0, 219 / 255.0, 199 / 255.0}, {244 / 255.0, 165 / 255.0, 130 / 255.0},
    {214 / 255.0, 96 / 255.0, 77 / 255.0},   {178 / 255.0, 24 / 255.0, 43 / 255.0},
    {103 / 255.0, 0 / 255.0, 31 / 255.0},
};

template <std::size_t N>
Rgb Interpolate(const RgbF (&table)[N], double t) {
  const double x = std::clamp(t, 0.0, 1.0) * static_cast<double>(N - 1);
  // The last anchor is its own cell so that t = 1 maps to it exactly.
  const std::size_t k = std::min(static_cast<std::size_t>(x), N - 2);
  const double u = x - static_cast<double>(k);
  auto channel = [u](double a, double b) {
    return static_cast<std::uint8_t>(std::lround(255.0 * ((1.0 - u) * a + u * b)));
  };
  const RgbF& a = table[k];
  const RgbF& b = table[k + 1];
  return {channel(a.r, b.r), channel(a.g, b.g), channel(a.b, b.b)};
}

}  // namespace

Rgb ColormapColor(ColormapKind kind, double t) {
  if (std::isnan(t)) return kNoDataRgb;
  switch (kind) {
    case ColormapKind::kViridis:
      return Interpolate(kViridis, t);
    case ColormapKind::kDiverging:
      return Interpolate(kDiverging, t);
  }
  return kNoDataRgb;
}

std::array<Rgb, 256> ColormapTable(ColormapKind kind) {
  std::array<Rgb, 256> lut;
  for (int k = 0; k < 256; ++k) lut[k] = ColormapColor(kind, k / 255.0);
  return lut;
}

}  // namespace magmap
