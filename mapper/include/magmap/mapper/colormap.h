// Colour maps for the heatmaps: a sequential, perceptually uniform one for
// layers with a natural order (intensity, inclination, uncertainty,
// coverage) and a diverging one, neutral at its centre, for signed layers
// (deviation, anomaly), so that "no disturbance" reads as white and the two
// signs as two hues of equal weight.
//
// - kViridis: matplotlib's viridis (van der Walt and Smith, 2015, CC0),
//   33 anchors taken from its 256-entry table at t = k/32; linear
//   interpolation between anchors stays within 1.7/255 of the full table.
//   Its lightness rises monotonically, so it also prints in grey scale and
//   reads for the common colour-vision deficiencies.
// - kDiverging: ColorBrewer's RdBu, 11 classes (Brewer, colorbrewer2.org),
//   reversed so that negative values are blue and positive red; the centre
//   t = 0.5 is the near-white #f7f7f7.
//
// t is the position along the map in [0, 1] (clamped; NaN gives the
// no-data grey kNoDataRgb). Colours are 8-bit sRGB.
#pragma once

#include <array>
#include <cstdint>

namespace magmap {

enum class ColormapKind { kViridis, kDiverging };

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};

// The grey of nodes without a value (and its hatching, a darker grey): no
// colour map produces a grey this dark (the diverging map's only near-grey
// is its centre, #f7f7f7).
inline constexpr Rgb kNoDataRgb{196, 196, 196};
inline constexpr Rgb kNoDataHatchRgb{160, 160, 160};

// The colour at t in [0, 1], linear in sRGB between the anchors.
Rgb ColormapColor(ColormapKind kind, double t);

// The same as a 256-entry lookup table (entry k is ColormapColor(k / 255)),
// what the renderer indexes per pixel.
std::array<Rgb, 256> ColormapTable(ColormapKind kind);

}  // namespace magmap
