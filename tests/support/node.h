// Test helpers for the ONNX Runtime tests: is node installed, and where onnxruntime-node is.
#pragma once
#include <cstdlib>
#include <string>

namespace grasp::testing {

inline bool node_installed() { return std::system("command -v node > /dev/null 2>&1") == 0; }

// $GRASP_NODE_MODULES, else build/npm/node_modules (where scripts/setup.sh installs the package).
inline std::string node_modules() {
  const char* env = std::getenv("GRASP_NODE_MODULES");
  return env ? env : GRASP_NODE_MODULES;
}

}  // namespace grasp::testing
