// magmap: the command line. Subcommands register themselves in commands.h;
// this file only parses, dispatches and turns errors into exit codes.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "magmap/navcore/errors.h"
#include "magmap_version.h"

namespace {

constexpr const char* kFooter = R"(Exit codes:
  0  success
  1  failure at run time (the input was valid but the work failed)
  2  bad usage or bad input (the message names the file, line and field)

Run 'magmap COMMAND --help' for the options of a command.
)";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"magmap: magnetic disturbance maps and map-aided pedestrian navigation", "magmap"};
  app.set_version_flag("--version", std::string("magmap ") + MAGMAP_VERSION_STRING);
  app.footer(kFooter);
  app.require_subcommand(1);
  app.fallthrough(false);

  magmap::cli::AddAllCommands(app);

  // CLI11 reports an unknown command only as "a subcommand is required";
  // name it instead.
  if (argc >= 2 && argv[1][0] != '-') {
    try {
      app.get_subcommand(argv[1]);
    } catch (const CLI::OptionNotFound&) {
      std::fprintf(stderr, "magmap: error: unknown command '%s' (see 'magmap --help')\n",
                   argv[1]);
      return magmap::kExitUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "magmap: error: %s (see 'magmap --help')\n", e.what());
    return magmap::kExitUsage;
  } catch (const magmap::InputError& e) {
    std::fprintf(stderr, "magmap: error: %s\n", e.what());
    return magmap::kExitUsage;
  } catch (const magmap::RuntimeError& e) {
    std::fprintf(stderr, "magmap: error: %s\n", e.what());
    return magmap::kExitRuntime;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magmap: error: %s\n", e.what());
    return magmap::kExitRuntime;
  }
  return magmap::kExitOk;
}
