// GRASP_FAULT (a kill or ENOSPC half-way through a write) and GRASP_FAULT_STEP (NaN or kill at a step).
#include "common/fault.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/check.h"

namespace grasp {
namespace {

struct WriteFault {
  std::string filename;  // empty: no fault injected
  long nth = 0;
  int error = 0;  // 0: SIGKILL; else the errno the write fails with
};

// A whole decimal number >= 1, or 0 when `s` is not one.
long positive(const std::string& s) {
  char* end = nullptr;
  const long n = s.empty() ? 0 : std::strtol(s.c_str(), &end, 10);
  return end != nullptr && *end == '\0' && n >= 1 ? n : 0;
}

WriteFault parse_write_fault() {
  const char* env = std::getenv("GRASP_FAULT");
  if (env == nullptr || *env == '\0') return {};
  const std::string s = env;
  std::string rest = s;
  int error = 0;
  const std::string enospc = ":enospc";
  if (rest.size() > enospc.size() && rest.compare(rest.size() - enospc.size(), enospc.size(), enospc) == 0) {
    rest.resize(rest.size() - enospc.size());
    error = ENOSPC;
  }
  const size_t colon = rest.rfind(':');
  const long n = colon == std::string::npos ? 0 : positive(rest.substr(colon + 1));
  GRASP_CHECK(colon != std::string::npos && colon > 0 && n >= 1,
              "GRASP_FAULT: expected FILENAME:N or FILENAME:N:enospc with N >= 1, got '", s, "'");
  return {rest.substr(0, colon), n, error};
}

struct StepFaultSpec {
  std::vector<std::pair<long, long>> ranges;  // inclusive global steps
  std::string what;                           // nan | nan_grad | kill; empty: none
  bool at(long step) const {
    for (const auto& [lo, hi] : ranges)
      if (step >= lo && step <= hi) return true;
    return false;
  }
};

StepFaultSpec parse_step_fault() {
  const char* env = std::getenv("GRASP_FAULT_STEP");
  if (env == nullptr || *env == '\0') return {};
  const std::string s = env;
  const size_t colon = s.rfind(':');
  StepFaultSpec spec;
  bool ok = colon != std::string::npos && colon > 0;
  if (ok) {
    spec.what = s.substr(colon + 1);
    ok = spec.what == "nan" || spec.what == "nan_grad" || spec.what == "kill";
    std::stringstream steps(s.substr(0, colon));
    for (std::string item; ok && std::getline(steps, item, ',');) {
      const size_t dash = item.find('-');
      const long lo = positive(item.substr(0, dash));
      const long hi = dash == std::string::npos ? lo : positive(item.substr(dash + 1));
      ok = lo >= 1 && hi >= lo;
      spec.ranges.emplace_back(lo, hi);
    }
  }
  GRASP_CHECK(ok, "GRASP_FAULT_STEP: expected STEPS:nan, STEPS:nan_grad or STEPS:kill with STEPS such as 4, 2-5 or "
                  "2,4-6 (global steps from 1), got '", s, "'");
  return spec;
}

}  // namespace

int fault_point_mid_write(const std::filesystem::path& path) {
  static const WriteFault spec = parse_write_fault();
  static std::atomic<long> hits{0};
  if (spec.filename.empty() || path.filename() != spec.filename) return 0;
  if (hits.fetch_add(1) + 1 != spec.nth) return 0;
  if (spec.error == 0) ::kill(::getpid(), SIGKILL);
  return spec.error;
}

StepFault nonfinite_fault_at(long step) {
  const StepFaultSpec spec = parse_step_fault();
  if (!spec.at(step)) return StepFault::none;
  if (spec.what == "nan") return StepFault::nan_loss;
  if (spec.what == "nan_grad") return StepFault::nan_gradient;
  return StepFault::none;
}

void fault_point_after_step(long step) {
  const StepFaultSpec spec = parse_step_fault();
  if (spec.what != "kill" || !spec.at(step)) return;
  // GRASP_FAULT_RANK=R: only the MPI rank R dies (the launcher's variable names this process's rank).
  const char* only = std::getenv("GRASP_FAULT_RANK");
  const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
  if (only != nullptr && *only != '\0' && std::string(only) != (rank != nullptr ? rank : "0")) return;
  ::kill(::getpid(), SIGKILL);
}

}  // namespace grasp
