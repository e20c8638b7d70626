// The list of magmap subcommands (commands.h).
#include "commands.h"

namespace magmap::cli {

void AddAllCommands(CLI::App& app) {
  AddDeclinationCommand(app);
  AddDemoCommand(app);
  AddSimulateCommand(app);
  AddEvaluateCommand(app);
  AddNavigateCommand(app);
  AddLogCommand(app);
  AddSiteCommand(app);
  AddDeviceCommand(app);
  AddMapCommand(app);
  AddCalibrateCommand(app);
  AddRenderCommand(app);
  AddSurveyCommand(app);
  AddMapSolveCommand(app);  // after AddMapCommand: it adds to `map`
}

}  // namespace magmap::cli
