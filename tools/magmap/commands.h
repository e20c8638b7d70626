// Registration of the magmap subcommands. Each Add*Command adds one
// subcommand (with its options and callback) to the application.
#pragma once

#include <CLI/CLI.hpp>

namespace magmap::cli {

void AddDeclinationCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);

}  // namespace magmap::cli
