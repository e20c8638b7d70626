#include "magmap/navcore/geodesy.h"

#include <cmath>
#include <string>

#include <GeographicLib/LocalCartesian.hpp>

#include "magmap/navcore/errors.h"

namespace magmap {

struct LocalEnu::Impl {
  GeographicLib::LocalCartesian lc;
};

LocalEnu::LocalEnu(const GeodeticPoint& origin) : origin_(origin) {
  if (!std::isfinite(origin.lat_deg) || std::abs(origin.lat_deg) > 90.0)
    throw InputError("", 0, "lat", "site origin latitude must be within [-90, 90] degrees, got " +
                                       std::to_string(origin.lat_deg));
  if (!std::isfinite(origin.lon_deg) || std::abs(origin.lon_deg) > 540.0)
    throw InputError("", 0, "lon", "site origin longitude must be within [-540, 540] degrees, got " +
                                       std::to_string(origin.lon_deg));
  if (!std::isfinite(origin.height_m))
    throw InputError("", 0, "height", "site origin height must be finite");
  impl_ = std::make_unique<Impl>(
      Impl{GeographicLib::LocalCartesian(origin.lat_deg, origin.lon_deg, origin.height_m)});
}

LocalEnu::~LocalEnu() = default;
LocalEnu::LocalEnu(const LocalEnu& other)
    : origin_(other.origin_), impl_(std::make_unique<Impl>(*other.impl_)) {}
LocalEnu& LocalEnu::operator=(const LocalEnu& other) {
  if (this != &other) {
    origin_ = other.origin_;
    impl_ = std::make_unique<Impl>(*other.impl_);
  }
  return *this;
}
LocalEnu::LocalEnu(LocalEnu&&) noexcept = default;
LocalEnu& LocalEnu::operator=(LocalEnu&&) noexcept = default;

Eigen::Vector3d LocalEnu::ToEnu(const GeodeticPoint& p) const {
  Eigen::Vector3d enu;
  impl_->lc.Forward(p.lat_deg, p.lon_deg, p.height_m, enu.x(), enu.y(), enu.z());
  return enu;
}

GeodeticPoint LocalEnu::ToGeodetic(const Eigen::Vector3d& p_enu_m) const {
  GeodeticPoint g;
  impl_->lc.Reverse(p_enu_m.x(), p_enu_m.y(), p_enu_m.z(), g.lat_deg, g.lon_deg, g.height_m);
  return g;
}

}  // namespace magmap
