// Helpers shared by the magmap subcommands: option conventions, the model
// loader with --model, JSON printing, progress on stderr.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "magmap/navcore/geomag.h"
#include "magmap/navcore/time.h"
#include "magmap/store/site_database.h"

namespace magmap::cli {

// The map version a command was asked for: `version`, or the site's latest
// when it is -1 (the --version / --map-version default). A site without a
// map, or another negative version, is an InputError on `field` of the
// database file.
std::int64_t ResolveMapVersion(const store::SiteDatabase& db, std::int64_t version,
                               const std::string& field);

// Refuses an output path that names one of the command's inputs (the same
// file, through any spelling or link): writing it would destroy the input.
// InputError on `field` (default --out) naming both; empty paths and inputs
// that do not exist are skipped.
void RefuseOutputOverInput(const std::string& out_path, const std::vector<std::string>& inputs,
                           const std::string& field = "--out");

// Loads the COF file given with --model, or the shipped WMM2025 model.
GeomagneticModel LoadModel(const std::string& model_path);

// Prints the model's validity warning for this date to stderr, if any.
void WarnIfOutsideValidity(const GeomagneticModel& model, double decimal_year);

// Resolves --date (empty: today, UTC) into a date; InputError when invalid.
CivilDate DateOrToday(const std::string& iso_date);

// A number for a JSON report: null when not finite (JSON has no NaN).
inline nlohmann::json JsonNumber(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

// Prints a JSON value on stdout, one object, pretty with two spaces.
void PrintJson(const nlohmann::json& j);

// Checks a latitude/longitude pair given on the command line.
void CheckLatLon(double lat_deg, double lon_deg);

// Checks a height above the ellipsoid given as `field` (finite, within the
// geomagnetic model's -1 km .. 850 km).
void CheckHeight(double height_m, const std::string& field);

}  // namespace magmap::cli
