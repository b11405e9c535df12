// Time budgets: a wall deadline, extended by the time the thread was descheduled in CPU mode.
#include "robot/time_budget.h"

#include <time.h>

namespace grasp::robot {

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

TimeBudget::TimeBudget(double budget_ms, BudgetClock clock)
    : start_(Clock::now()), budget_ms_(budget_ms), clock_(clock) {
  deadline_ = start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(budget_ms));
  if (clock_ == BudgetClock::kThreadCpu) cpu_start_ms_ = thread_cpu_ms();
}

bool TimeBudget::expired() {
  const Clock::time_point now = Clock::now();
  if (now < deadline_) return false;
  if (clock_ == BudgetClock::kWall) return true;
  // CPU time never exceeds wall time, so only now can the CPU budget be used up: check it, and if
  // the thread was descheduled meanwhile, move the wall deadline by the CPU time still left.
  const double left_ms = budget_ms_ - (thread_cpu_ms() - cpu_start_ms_);
  if (left_ms <= 0) return true;
  deadline_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(left_ms));
  return false;
}

double TimeBudget::elapsed_ms() const {
  return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
}

}  // namespace grasp::robot
