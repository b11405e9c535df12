// Subcommand registry of the `grasp` binary: each cmd_*.cpp registers itself at static-init time.
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace grasp::cli {

// A subcommand: `setup` adds its options to `sub` and returns the function that runs it
// (returning the process exit code).
struct Command {
  std::string name;
  std::string description;
  std::function<std::function<int()>(CLI::App& sub)> setup;
};

std::vector<Command>& registry();

// Use at namespace scope: static const bool registered = register_command({...});
bool register_command(Command command);

}  // namespace grasp::cli
