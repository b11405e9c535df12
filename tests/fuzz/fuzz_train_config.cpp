// Fuzzes the train config YAML (parse_config) with `--set` overrides, and the to_yaml/parse_config round trip.
// Input: YAML text; lines starting with "#--set " (YAML comments) are also passed as --set overrides.
#include <cstdint>
#include <sstream>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "train/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  const std::string text = fuzz::as_text(data, size);
  std::vector<std::string> overrides;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("#--set ", 0) == 0) overrides.push_back(line.substr(7));
  train::TrainConfig config;
  try {
    config = train::parse_config(text, "fuzz.yaml", overrides);
  } catch (const Error&) {
    return 0;
  }
  // A resumed run reads back to_yaml's output: it must parse, to the same configuration.
  const std::string resolved = train::to_yaml(config);
  train::TrainConfig again;
  try {
    again = train::parse_config(resolved, "resolved.yaml");
  } catch (const Error& e) {
    fuzz::fail("to_yaml output does not parse back:", std::string(e.what()) + "\n" + resolved);
  }
  if (train::to_yaml(again) != resolved) fuzz::fail("to_yaml round trip differs:", resolved);
  return 0;
}
