#include "magmap/navcore/map_field_reference.h"

#include <cmath>

#include "magmap/navcore/frames.h"

namespace magmap {

MapFieldReference::MapFieldReference(const SiteMap& map, const MapFieldReferenceOptions& options)
    : map_(map), options_(options) {}

bool MapFieldReference::Lookup(const Eigen::Vector2d& p_en_m, int floor,
                               FieldExpectation* out) const {
  const FloorMap* fm = map_.FindFloor(floor);
  if (fm == nullptr && options_.single_floor_for_all && map_.floors.size() == 1)
    fm = &map_.floors.front();
  if (fm == nullptr) return false;
  const BilinearWeights w = ComputeBilinearWeights(fm->grid, p_en_m);
  if (!w.inside) return false;
  const auto sample = [&](const char* name) -> LayerSample {
    const MapLayer* l = fm->FindLayer(name);
    return l == nullptr ? LayerSample{} : ApplyBilinear(w, l->values);
  };
  if (const MapLayer* cov = fm->FindLayer(layer::kCoverage)) {
    const LayerSample c = ApplyBilinear(w, cov->values);
    if (!std::isfinite(c.value) || c.value > options_.max_coverage_m) return false;
  }
  const FieldSample f = fm->LookupField(p_en_m);
  *out = FieldExpectation{};
  const LayerSample dev = sample(layer::kDeviation);
  if (std::isfinite(dev.value)) {
    out->deviation_rad = DegToRad(dev.value);
    out->deviation_gradient_rad_per_m = dev.gradient_en_per_m * kRadPerDeg;
  } else if (f.field_enu_uT.allFinite()) {
    // delta = atan2(F_E, F_N) - D; d delta / dp = (F_N dF_E - F_E dF_N) / H^2.
    const double fe = f.field_enu_uT.x(), fn = f.field_enu_uT.y();
    const double h2 = fe * fe + fn * fn;
    if (h2 < 1e-6) return false;
    out->deviation_rad = WrapPi(std::atan2(fe, fn) - options_.wmm_declination_rad);
    out->deviation_gradient_rad_per_m =
        ((fn * f.J_field_p.row(0) - fe * f.J_field_p.row(1)) / h2).transpose();
  } else {
    return false;
  }
  const LayerSample sig = sample(layer::kSigmaDeviation);
  out->deviation_sigma_rad = std::isfinite(sig.value)
                                ? options_.sigma_scale * DegToRad(sig.value)
                                : options_.default_sigma_deviation_rad;
  if (out->deviation_sigma_rad > options_.max_sigma_deviation_rad) return false;
  if (f.field_enu_uT.allFinite()) {
    const Eigen::Vector3d F = f.field_enu_uT;
    out->magnitude_uT = F.norm();
    out->inclination_rad = std::atan2(-F.z(), std::hypot(F.x(), F.y()));
  } else {
    const LayerSample in = sample(layer::kIntensity), inc = sample(layer::kInclination);
    if (!std::isfinite(in.value) || !std::isfinite(inc.value)) return false;
    out->magnitude_uT = in.value;
    out->inclination_rad = DegToRad(inc.value);
  }
  const LayerSample se = sample(layer::kSigmaFieldEast), sn = sample(layer::kSigmaFieldNorth),
                    su = sample(layer::kSigmaFieldUp);
  out->magnitude_sigma_uT = std::isfinite(se.value) && std::isfinite(sn.value) && std::isfinite(su.value)
                                ? std::sqrt(se.value * se.value + sn.value * sn.value + su.value * su.value)
                                : options_.default_sigma_magnitude_uT;
  out->from_map = true;
  return true;
}

}  // namespace magmap
