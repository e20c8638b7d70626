// What the compass should see at a place: the reference the compass gate
// and the compass correction use.
//
// The plain reference is the geomagnetic model at the site (no local
// deviation). A site map (issue #9) provides the local field instead:
// deviation delta(p) = local declination - WMM declination, its
// uncertainty and gradient, and the expected magnitude and inclination.
#pragma once

#include <Eigen/Core>

namespace magmap {

struct FieldExpectation {
  double deviation_rad = 0.0;        // add to (compass azimuth + WMM declination)
  double deviation_sigma_rad = 0.0;  // 1 sigma of the deviation
  Eigen::Vector2d deviation_gradient_rad_per_m = Eigen::Vector2d::Zero();  // d delta / d(E, N)
  double magnitude_uT = 0.0;         // expected |F|
  double inclination_rad = 0.0;      // expected inclination, positive down
  double magnitude_sigma_uT = 0.0;   // how well the magnitude is known
  bool from_map = false;             // false: the global model only
};

class FieldReference {
 public:
  virtual ~FieldReference() = default;
  // The expectation at an ENU position on a floor. Returns false when this
  // reference has nothing there (the caller falls back to the model).
  virtual bool Lookup(const Eigen::Vector2d& p_en_m, int floor, FieldExpectation* out) const = 0;
};

// The global model everywhere: zero deviation, the model's magnitude and
// inclination at the site.
class ModelFieldReference : public FieldReference {
 public:
  ModelFieldReference(double magnitude_uT, double inclination_rad)
      : magnitude_uT_(magnitude_uT), inclination_rad_(inclination_rad) {}
  bool Lookup(const Eigen::Vector2d&, int, FieldExpectation* out) const override {
    *out = FieldExpectation{};
    out->magnitude_uT = magnitude_uT_;
    out->inclination_rad = inclination_rad_;
    return true;
  }

 private:
  double magnitude_uT_;
  double inclination_rad_;
};

}  // namespace magmap
