// Registration of the magmap subcommands. Each Add*Command adds one
// subcommand (with its options and callback) to the application.
#pragma once

#include <CLI/CLI.hpp>

namespace magmap::cli {

// Adds every subcommand below, in the order `magmap --help` lists them
// (commands.cc). `magmap demo` builds its own application with it to run
// the real subcommands step by step.
void AddAllCommands(CLI::App& app);

void AddDeclinationCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddSimulateCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
void AddLogCommand(CLI::App& app);
void AddNavigateCommand(CLI::App& app);
void AddSiteCommand(CLI::App& app);    // site create/show/check
void AddDeviceCommand(CLI::App& app);  // device list/add
void AddMapCommand(CLI::App& app);     // map list/show/export/delete
void AddCalibrateCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);  // heatmap PNG of a map layer
void AddSurveyCommand(CLI::App& app);    // survey import
void AddMapSolveCommand(CLI::App& app);  // map solve (after AddMapCommand)

}  // namespace magmap::cli
