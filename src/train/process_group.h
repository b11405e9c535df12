// The processes of one data-parallel training: MPI's world when `grasp` was started by mpirun
// (and built with MPI), otherwise this process alone. Collectives are called from one thread.
#pragma once
#include <cstddef>
#include <string>

namespace grasp::train {

class ProcessGroup {
 public:
  // Joins the launcher's group (MPI_Init) when the environment says a launcher started this
  // process (OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK); otherwise a group of one, with no MPI
  // call at all. Throws when launched by mpirun but built without MPI.
  static ProcessGroup& world();
  // This process alone, whatever started it, with no MPI call (a library caller's run, e.g. Python's
  // ginnet.train under a launcher it does not mean for training).
  static ProcessGroup& single();
  ~ProcessGroup();  // MPI_Finalize where MPI_Init was called
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool distributed() const { return size_ > 1; }

  // In place over every rank: elementwise sums (float, double) and rank 0's values (broadcast).
  void sum(float* values, size_t n);
  void sum(double* values, size_t n);
  void broadcast(float* values, size_t n);
  void broadcast(double* values, size_t n);
  bool any(bool local);  // true on every rank when it is true on one of them

  // Seconds spent in collectives since the last call (the cost of being distributed).
  double take_collective_seconds();

  // Ends every rank of the run (MPI_Abort) with `exit_code`, after printing `line` on stderr
  // (the other ranks' after 2 s, with their rank: rank 0's abort usually ends them first).
  [[noreturn]] void abort(const std::string& line, int exit_code);

  static bool built_with_mpi();

 private:
  explicit ProcessGroup(bool join_launcher);
  enum class Kind { floats, doubles };
  enum class Op { sum, broadcast };
  void collective(void* values, size_t n, Kind kind, Op op);  // in place, rank 0 the broadcast root
  int rank_ = 0, size_ = 1;
  bool mpi_ = false;
  double collective_seconds_ = 0;
};

}  // namespace grasp::train
