// The map solve's report (MapSolveSummary) as the map version's statistics
// JSON and as text: `magmap map solve` writes and prints it, `magmap map
// show` reads it back from the site database and prints the same lines.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "magmap/mapper/map_solver.h"

namespace magmap::cli {

// The report as stored (non-finite numbers as null).
nlohmann::json SolveReportJson(const MapSolveSummary& s);

// The report back from its JSON: nullopt when `j` is not one (a map written
// by another tool, a field of the wrong type); missing keys keep their
// defaults, null numbers read as NaN. The per-knot heading series and the
// soft iron are not read back (the text does not show them).
std::optional<MapSolveSummary> SolveReportFromJson(const nlohmann::json& j);
// The same from the stored text (a map version's statistics_json); text
// that is no JSON is no report either.
std::optional<MapSolveSummary> SolveReportFromText(const std::string& text);

// The report's lines under a headline, each indented by two spaces: the
// residuals, the solver, the roughness, the vertical currents, the tracks.
void PrintSolveReport(const MapSolveSummary& s);

}  // namespace magmap::cli
