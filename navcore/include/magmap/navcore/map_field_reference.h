// The site map as the compass's reference: what the navigator should expect
// the magnetometer to see at its estimated position (issue #9).
//
// At the filter's position p on floor f the map gives, bilinearly:
//   delta(p)        the local deviation (deviation layer; else computed
//                   from the field layers as atan2(F_E, F_N) - D_WMM),
//   sigma_delta(p)  its uncertainty (sigma_deviation layer; else a default),
//   grad delta(p)   its gradient (rad/m) -- the navigator adds
//                   grad^T P_pos grad to the compass variance, so a compass
//                   update where the deviation changes fast is trusted less
//                   when the position is uncertain,
//   |F|(p), I(p)    expected magnitude and inclination for the gate.
// The map's sigma layers are multiplied by `sigma_scale` (a calibration:
// the bench compares them with the map's actual error along a route).
// Outside the floor's grid, on a floor the map does not have, where the
// coverage layer says the nearest survey sample is farther than
// `max_coverage_m`, where the (scaled) deviation sigma exceeds
// `max_sigma_deviation_rad`, or where a layer has no value, Lookup()
// returns false and the navigator falls back to the global model.
#pragma once

#include <cmath>

#include "magmap/navcore/field_reference.h"
#include "magmap/navcore/site_map.h"

namespace magmap {

struct MapFieldReferenceOptions {
  double max_coverage_m = 3.0;             // farther from the survey: not trusted
  double default_sigma_deviation_rad = 0.035;  // ~2 deg when the map has no sigma layer
  double default_sigma_magnitude_uT = 1.0;
  double wmm_declination_rad = 0.0;        // D_WMM at the site, for maps without a deviation layer
  double sigma_scale = 1.0;                // multiplies the map's sigma_deviation layer
  double max_sigma_deviation_rad = INFINITY;  // a poorer map there: not trusted (fallback)
  bool single_floor_for_all = true;        // a one-floor map serves every floor
};

class MapFieldReference : public FieldReference {
 public:
  // Keeps a reference to `map`: it must outlive this object.
  MapFieldReference(const SiteMap& map, const MapFieldReferenceOptions& options = {});
  bool Lookup(const Eigen::Vector2d& p_en_m, int floor, FieldExpectation* out) const override;

 private:
  const SiteMap& map_;
  MapFieldReferenceOptions options_;
};

}  // namespace magmap
