// Entry point of the `grasp` binary: dispatches to registered subcommands, one clear line on error.
#include <cstdio>
#include <exception>
#include <map>

#include "cli/command.h"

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
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) return run();
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "grasp: error: %s\n", e.what());
    return 1;
  }
}
