// Entry point of the `grasp` binary: dispatches to registered subcommands, one clear line on error.
#include <cstdio>
#include <exception>
#include <map>

#include "cli/command.h"
#include "common/check.h"

namespace grasp::cli {

std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}

bool register_command(Command command) {
  registry().push_back(std::move(command));
  return true;
}

}  // namespace grasp::cli

int main(int argc, char** argv) {
  CLI::App app{"grasp: train, evaluate and deploy generative grasp networks (GI-NNet, RGI-NNet)"};
  app.require_subcommand(0, 1);
  app.set_version_flag("--version", std::string("grasp ") + GRASP_VERSION);
  auto commands = grasp::cli::registry();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, std::function<int()>> runners;
  for (const auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.description);
    runners[sub] = c.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ValidationError& e) {  // an option's value failed its check (a missing file...)
    std::fprintf(stderr, "grasp: error: %s\n", e.what());
    return grasp::kExitBadInput;
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? grasp::kExitOk : grasp::kExitUsage;  // --help and --version exit 0
  }
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) return run();
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const grasp::RuntimeFailure& e) {
    std::fprintf(stderr, "grasp: error: %s\n", e.what());
    return grasp::kExitRuntime;
  } catch (const grasp::Error& e) {
    std::fprintf(stderr, "grasp: error: %s\n", e.what());
    return grasp::kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "grasp: error: %s\n", e.what());
    return grasp::kExitRuntime;
  }
}
