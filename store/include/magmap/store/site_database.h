// The site database: one SQLite file per site holding the site's origin and
// floors, its grid per floor, devices with their calibration profiles,
// imported surveys (the sensor samples as typed blobs), and versioned,
// immutable maps with their layers.
//
// Contract (docs/ARCHITECTURE.md, "Site database"):
// - Every write runs in one transaction; a write that fails, or a process
//   killed in the middle, leaves the database as it was before it (WAL
//   journal, synchronous=FULL: a committed map survives a power loss too).
// - A map version is immutable: there is no update path, and triggers in
//   the file refuse UPDATE of map rows. Versions are never reused or
//   renumbered; DeleteMap removes one version entirely.
// - Readers see one consistent snapshot per call while a writer writes
//   (WAL), from other connections or processes.
// - Errors: InputError (exit 2) for a file that is not a magmap database,
//   is corrupt, has a newer schema than this code, or for a request naming
//   something that does not exist; RuntimeError (exit 1) for a locked
//   database (busy beyond the timeout), a full disk, an I/O failure. A
//   failed open or write changes nothing in the file.
//
// A SiteDatabase is one connection: use it from one thread at a time; open
// one per thread or process for concurrency.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/site_map.h"
#include "magmap/navcore/time.h"

namespace magmap::store {

// PRAGMA user_version of the files this code writes; older files are
// migrated forward on open, newer ones refused.
inline constexpr int kSchemaVersion = 2;
// PRAGMA application_id: "MGMP" as a big-endian 32-bit integer.
inline constexpr std::int32_t kApplicationId = 0x4D474D50;

struct SiteInfo {
  std::string name;
  GeodeticPoint origin;     // the ENU origin (WGS84; height above the ellipsoid)
  CivilDate date;           // reference date for the geomagnetic model (WMM)
  std::string notes;
  std::string created_utc;  // set when the database is created (ISO 8601)
};

// The rectangle a floor's grid must cover, ENU metres.
struct Extent {
  double east0_m = 0.0;
  double north0_m = 0.0;
  double east1_m = 0.0;
  double north1_m = 0.0;
};

// A floor as given to Create / AddFloor.
struct FloorSpec {
  int index = 0;           // 0 ground, negative below
  std::string name;        // empty: "floor N"
  double height_m = 0.0;   // ENU up of the floor level (m)
  Extent extent;
  double spacing_m = 1.0;  // node spacing (m)
};

// A floor as stored: the spec and the grid it gives (GridSpec::FromExtent).
struct FloorInfo {
  int index = 0;
  std::string name;
  double height_m = 0.0;
  Extent extent;
  GridSpec grid;
};

struct DeviceInfo {
  std::string name;                 // unique within the site
  std::string model;
  std::string profile_json = "{}";  // calibration profile (calib/), JSON text
};

struct DeviceRecord {
  std::int64_t id = 0;
  std::string name;
  std::string model;
  std::string profile_json;
  std::string created_utc;
};

struct SurveyImportOptions {
  std::string name;                       // empty: the log's file name
  std::optional<std::int64_t> device_id;  // a device of this site
  std::optional<int> floor_index;         // a floor of this site
  std::string notes;
};

struct SurveyRecord {
  std::int64_t id = 0;
  std::string name;
  std::optional<std::int64_t> device_id;
  std::optional<int> floor_index;
  std::string imported_utc;
  std::string source_path;
  std::string format;
  std::string device;  // the log's own device text
  double start_unix_s = NAN;
  double duration_s = 0.0;
  std::string notes;
  std::map<std::string, std::int64_t> stream_rows;  // stream name -> samples
  std::int64_t stored_bytes = 0;                    // blob bytes
};

// What a solve hands to WriteMap.
struct MapWrite {
  SiteMap map;  // the floors must be floors of the site; origin is ignored
  std::string label;
  std::string solver_settings_json = "{}";
  std::string statistics_json = "{}";
  std::vector<std::int64_t> survey_ids;  // the surveys the solve used
};

struct MapLayerInfo {
  int floor_index = 0;
  std::string name;
  std::string unit;
  std::string dtype;  // "f8le" or "f4le"
  int nx = 0;
  int ny = 0;
  std::int64_t bytes = 0;
};

struct MapRecord {
  std::int64_t version = 0;
  std::string created_utc;
  std::string label;
  std::string solver_settings_json;
  std::string statistics_json;
  std::vector<std::int64_t> survey_ids;
  std::vector<FloorMap> floors;  // geometry only: grid, height; no layers
  std::vector<MapLayerInfo> layers;
};

struct MapLoadOptions {
  std::optional<int> floor_index;   // only this floor (InputError if absent)
  std::vector<std::string> layers;  // only these layers (empty: all)
};

struct OpenOptions {
  bool read_only = false;
  // How long a write waits for another writer's lock before RuntimeError.
  int busy_timeout_ms = 5000;
  // Caps the file at this many pages (0: no cap). A write that would grow
  // the file beyond it fails as a full disk would (tests use it to check
  // the full-disk path; a deployment may use it as a quota).
  std::int64_t max_page_count = 0;
};

// Called during a long write with the bytes written so far and the total;
// it may throw to abandon the write (nothing is then written).
using WriteProgress = std::function<void(std::int64_t done_bytes, std::int64_t total_bytes)>;

class SiteDatabase {
 public:
  // Creates a new site database at `path` with its site and floors (at
  // least one). Refuses (InputError) when the file exists; validates the
  // site (finite lat/lon in range, a name) and the floors (distinct
  // indices, valid extents). On failure no file is left behind.
  static SiteDatabase Create(const std::string& path, const SiteInfo& site,
                             const std::vector<FloorSpec>& floors,
                             const OpenOptions& options = {});
  // Opens an existing database, migrating an older schema forward (not
  // when read_only: InputError then). InputError when the file is missing,
  // not SQLite, not magmap, or of a newer schema.
  static SiteDatabase Open(const std::string& path, const OpenOptions& options = {});

  ~SiteDatabase();
  SiteDatabase(SiteDatabase&&) noexcept;
  SiteDatabase& operator=(SiteDatabase&&) noexcept;

  const std::string& path() const;
  int schema_version() const;
  // The schema version the file had when opened (older when migrated).
  int opened_schema_version() const;

  SiteInfo GetSite() const;
  std::vector<FloorInfo> ListFloors() const;
  FloorInfo GetFloor(int index) const;  // InputError when absent
  void AddFloor(const FloorSpec& floor);

  // Adds a device; InputError when the name is taken or the JSON invalid.
  std::int64_t AddDevice(const DeviceInfo& device);
  // Replaces a device's calibration profile (devices are not versioned).
  void UpdateDeviceProfile(std::int64_t id, const std::string& profile_json);
  std::vector<DeviceRecord> ListDevices() const;
  DeviceRecord GetDevice(std::int64_t id) const;

  // Stores a sensor log as one survey: metadata in a row, each non-empty
  // stream as one typed blob. Returns the survey id.
  std::int64_t ImportSurvey(const SensorLog& log, const SurveyImportOptions& options = {});
  // The log as imported, bit for bit (problems and skipped tags included).
  SensorLog LoadSurvey(std::int64_t id) const;
  SurveyRecord GetSurvey(std::int64_t id) const;
  std::vector<SurveyRecord> ListSurveys() const;
  // InputError when a map uses the survey (delete the maps first).
  void DeleteSurvey(std::int64_t id);

  // Writes a new map version in one transaction and returns its number.
  // InputError when the map is inconsistent (SiteMap::Validate), names a
  // floor or survey the site does not have, or carries invalid JSON.
  std::int64_t WriteMap(const MapWrite& map, const WriteProgress& progress = {});
  std::vector<MapRecord> ListMaps() const;
  MapRecord GetMap(std::int64_t version) const;  // InputError when absent
  std::optional<std::int64_t> LatestMapVersion() const;
  // The map's floors and layers, verified against their checksums
  // (InputError "corrupt" on a mismatch); origin from the site.
  SiteMap LoadMap(std::int64_t version, const MapLoadOptions& options = {}) const;
  // Removes a version with its layers and links; InputError when absent.
  void DeleteMap(std::int64_t version);

  // PRAGMA integrity_check plus every blob's checksum. Returns the problems
  // found, empty when the file is sound.
  std::vector<std::string> Check() const;

  // The connection (opaque; defined in store/src).
  struct Impl;

 private:
  explicit SiteDatabase(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace magmap::store
