#include "cli_common.h"

#include <cmath>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <optional>

#include "magmap/navcore/errors.h"

namespace magmap::cli {

void RefuseOutputOverInput(const std::string& out_path, const std::vector<std::string>& inputs,
                           const std::string& field) {
  if (out_path.empty()) return;
  for (const std::string& in : inputs) {
    if (in.empty()) continue;
    std::error_code ec;
    if (std::filesystem::equivalent(out_path, in, ec) && !ec)
      throw InputError("", 0, field, "'" + out_path + "' is also an input of this command ('" + in +
                                         "'); writing it would destroy it: choose another path");
  }
}

GeomagneticModel LoadModel(const std::string& model_path) {
  return model_path.empty() ? GeomagneticModel::LoadDefault()
                            : GeomagneticModel::LoadCof(model_path);
}

void WarnIfOutsideValidity(const GeomagneticModel& model, double decimal_year) {
  const std::string w = model.ValidityWarning(decimal_year);
  if (!w.empty()) std::fprintf(stderr, "magmap: %s\n", w.c_str());
}

CivilDate DateOrToday(const std::string& iso_date) {
  return iso_date.empty() ? TodayUtc() : ParseIsoDate(iso_date, "--date");
}

std::int64_t ResolveMapVersion(const store::SiteDatabase& db, std::int64_t version,
                               const std::string& field) {
  if (version >= 0) return version;
  if (version != -1) throw InputError(db.path(), 0, field, "no map version " + std::to_string(version));
  const std::optional<std::int64_t> latest = db.LatestMapVersion();
  if (!latest) throw InputError(db.path(), 0, field, "the site has no map yet (run 'magmap map solve' first)");
  return *latest;
}

void PrintJson(const nlohmann::json& j) { std::cout << j.dump(2) << "\n"; }

void CheckLatLon(double lat_deg, double lon_deg) {
  if (!std::isfinite(lat_deg) || lat_deg < -90.0 || lat_deg > 90.0)
    throw InputError("", 0, "--lat", "latitude must be within [-90, 90] degrees");
  if (!std::isfinite(lon_deg) || lon_deg < -180.0 || lon_deg > 360.0)
    throw InputError("", 0, "--lon", "longitude must be within [-180, 360] degrees");
}

void CheckHeight(double height_m, const std::string& field) {
  if (!(std::isfinite(height_m) && height_m >= -1000.0 && height_m <= 850000.0))
    throw InputError("", 0, field, "a height from -1000 m to 850 km (the geomagnetic model's range)");
}

}  // namespace magmap::cli
