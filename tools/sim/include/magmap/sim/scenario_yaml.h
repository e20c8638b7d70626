// Reading a scenario from YAML (maps/*.yaml). This is the simulator's input
// edge: the one place that parses text; everything it returns is values.
//
// Every error is an InputError naming the file, the line (from yaml-cpp's
// Mark) and the key path ("routes[1].points[3].floor"). Unknown keys are
// errors too (a misspelt key would otherwise be ignored silently). The
// schema, with units in the key names, is documented in docs/formats.md
// ("Scenario files") and by the shipped scenarios.
#pragma once

#include <string>

#include "magmap/sim/scenario.h"

namespace magmap::sim {

// Reads the scenario file at `path`. Throws InputError (unreadable file,
// YAML syntax, missing or invalid key).
Scenario LoadScenario(const std::string& path);
// The same from YAML text; `name` is used as the file in messages.
Scenario ParseScenario(const std::string& yaml_text, const std::string& name);

}  // namespace magmap::sim
