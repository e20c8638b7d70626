// Local East-North-Up coordinates at a site origin on the WGS84 ellipsoid.
//
// The site's world frame is the tangent plane at (lat0, lon0, h0); positions
// are p_enu_m. The conversion is exact (GeographicLib::LocalCartesian:
// geodetic -> ECEF -> rotation into the local frame), not a flat-earth
// approximation, so a round trip is exact to rounding at any distance.
#pragma once

#include <memory>

#include <Eigen/Core>

namespace magmap {

struct GeodeticPoint {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_m = 0.0;  // above the WGS84 ellipsoid
};

class LocalEnu {
 public:
  // Throws InputError when the origin is not a valid latitude/longitude
  // (|lat| > 90, |lon| > 540 or not finite).
  explicit LocalEnu(const GeodeticPoint& origin);
  LocalEnu(double lat0_deg, double lon0_deg, double h0_m = 0.0)
      : LocalEnu(GeodeticPoint{lat0_deg, lon0_deg, h0_m}) {}
  ~LocalEnu();
  LocalEnu(const LocalEnu& other);
  LocalEnu& operator=(const LocalEnu& other);
  LocalEnu(LocalEnu&&) noexcept;
  LocalEnu& operator=(LocalEnu&&) noexcept;

  const GeodeticPoint& origin() const { return origin_; }

  // Geodetic -> local ENU (metres).
  Eigen::Vector3d ToEnu(const GeodeticPoint& p) const;
  Eigen::Vector3d ToEnu(double lat_deg, double lon_deg, double height_m = 0.0) const {
    return ToEnu(GeodeticPoint{lat_deg, lon_deg, height_m});
  }
  // Local ENU (metres) -> geodetic.
  GeodeticPoint ToGeodetic(const Eigen::Vector3d& p_enu_m) const;

 private:
  struct Impl;
  GeodeticPoint origin_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magmap
