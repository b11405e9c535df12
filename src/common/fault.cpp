// GRASP_FAULT=FILENAME:N: a SIGKILL in the middle of the N-th atomic write of FILENAME.
#include "common/fault.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>

#include "common/check.h"

namespace grasp {
namespace {

struct FaultSpec {
  std::string filename;  // empty: no fault injected
  long nth = 0;
};

FaultSpec parse_fault_env() {
  const char* env = std::getenv("GRASP_FAULT");
  if (env == nullptr || *env == '\0') return {};
  const std::string s = env;
  const size_t colon = s.rfind(':');
  char* end = nullptr;
  const long n = colon == std::string::npos ? 0 : std::strtol(s.c_str() + colon + 1, &end, 10);
  GRASP_CHECK(colon != std::string::npos && colon > 0 && end != nullptr && *end == '\0' && n >= 1,
              "GRASP_FAULT: expected FILENAME:N with N >= 1, got '", s, "'");
  return {s.substr(0, colon), n};
}

}  // namespace

void fault_point_mid_write(const std::filesystem::path& path) {
  static const FaultSpec spec = parse_fault_env();
  static std::atomic<long> hits{0};
  if (spec.filename.empty() || path.filename() != spec.filename) return;
  if (hits.fetch_add(1) + 1 == spec.nth) ::kill(::getpid(), SIGKILL);
}

}  // namespace grasp
