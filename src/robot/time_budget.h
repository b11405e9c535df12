// A solve's time budget, counted in wall-clock time or in the solving thread's CPU time.
#pragma once
#include <chrono>

namespace grasp::robot {

// kThreadCpu: time the thread spends descheduled (a loaded machine) does not count, so a solve is not
// cut short by preemption; checked cheaply (the CPU clock is read only once the wall time is up).
// kWall: plain wall-clock time.
enum class BudgetClock { kWall, kThreadCpu };

class TimeBudget {
 public:
  TimeBudget(double budget_ms, BudgetClock clock);
  // True once the budget is used up.
  bool expired();
  // Wall-clock milliseconds since construction.
  double elapsed_ms() const;

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_, deadline_;
  double budget_ms_;
  double cpu_start_ms_ = 0;
  BudgetClock clock_;
};

// CPU time of the calling thread, in milliseconds.
double thread_cpu_ms();

}  // namespace grasp::robot
