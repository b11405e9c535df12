// Fault injection for crash tests; both variables are unset (always, outside tests): no effect.
//   GRASP_FAULT=FILENAME:N         SIGKILL half-way through the N-th write of a file named FILENAME
//   GRASP_FAULT=FILENAME:N:enospc  that write fails with ENOSPC instead (a full disk)
//   GRASP_FAULT_STEP=STEPS:WHAT    at global training steps STEPS (1-based: "4", "2-5", "2,4-6"):
//     nan       the step's loss is NaN
//     nan_grad  one gradient value is NaN after backward (the loss stays finite)
//     kill      SIGKILL right after the step is applied (before anything of it is saved); with
//               GRASP_FAULT_RANK=R only on MPI rank R (a data-parallel rank that dies)
#pragma once
#include <filesystem>

namespace grasp {

// Called by every run-file write (write_file_atomic, appended log lines) after half of `path`'s
// bytes are written. Returns 0, or the errno the write must fail with (GRASP_FAULT ...:enospc).
int fault_point_mid_write(const std::filesystem::path& path);

enum class StepFault { none, nan_loss, nan_gradient };

// The non-finite value GRASP_FAULT_STEP asks for at global training step `step` (the variable is
// read on every call, so an in-process test may set it between runs).
StepFault nonfinite_fault_at(long step);

// SIGKILLs the process when GRASP_FAULT_STEP asks for a kill at `step`; called once it is applied.
void fault_point_after_step(long step);

}  // namespace grasp
