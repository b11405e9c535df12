// Entry point of the `grasp` binary: dispatches to registered subcommands, one clear line on error.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>

#include "cli/command.h"
#include "common/check.h"
#include "common/suggest.h"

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

namespace {

// The first --option of argv that the chosen command lacks, and " (did you mean '--checkpoint'?)"
// when one of its options is close.
std::pair<std::string, std::string> option_hint(CLI::App& app, int argc, char** argv) {
  CLI::App* command = &app;
  for (CLI::App* sub : app.get_subcommands()) command = sub;
  std::vector<std::string> names;
  for (const CLI::Option* o : command->get_options())
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) continue;
    const std::string name = arg.substr(0, arg.find('='));
    if (std::find(names.begin(), names.end(), name) == names.end()) return {name, grasp::did_you_mean(name, names)};
  }
  return {};
}

}  // namespace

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
  if (argc > 1 && argv[1][0] != '-') {  // a mistyped command: name the closest one
    std::vector<std::string> names;
    for (const auto& c : commands) names.push_back(c.name);
    if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
      std::fprintf(stderr, "grasp: error: unknown command '%s'%s; `grasp --help` lists the commands\n", argv[1],
                   grasp::did_you_mean(argv[1], names).c_str());
      return grasp::kExitUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ExtrasError& e) {  // an unknown option: name the closest one of its command
    std::fprintf(stderr, "grasp: error: %s%s\n", e.what(), option_hint(app, argc, argv).second.c_str());
    return grasp::kExitUsage;
  } catch (const CLI::RequiredError& e) {  // often a required option mistyped: say so first
    const auto [unknown, hint] = option_hint(app, argc, argv);
    if (hint.empty()) return app.exit(e) == 0 ? grasp::kExitOk : grasp::kExitUsage;
    std::fprintf(stderr, "grasp: error: unknown option '%s'%s\n", unknown.c_str(), hint.c_str());
    return grasp::kExitUsage;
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
