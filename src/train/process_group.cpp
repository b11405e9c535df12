// ProcessGroup over MPI (GRASP_HAVE_MPI: Debian's OpenMPI) or a single process.
#include "train/process_group.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "common/check.h"

#ifdef GRASP_HAVE_MPI
#include <mpi.h>
#endif

namespace grasp::train {

namespace {

using Clock = std::chrono::steady_clock;

bool launched_by_mpi() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (const char* v = std::getenv(var); v != nullptr && *v != '\0') return true;
  return false;
}

// Times one collective into `total`.
struct Timed {
  double& total;
  Clock::time_point start = Clock::now();
  ~Timed() { total += std::chrono::duration<double>(Clock::now() - start).count(); }
};

}  // namespace

bool ProcessGroup::built_with_mpi() {
#ifdef GRASP_HAVE_MPI
  return true;
#else
  return false;
#endif
}

ProcessGroup& ProcessGroup::world() {
  static ProcessGroup group(true);
  return group;
}

ProcessGroup& ProcessGroup::single() {
  static ProcessGroup group(false);
  return group;
}

ProcessGroup::ProcessGroup(bool join_launcher) {
  if (!join_launcher || !launched_by_mpi()) return;
#ifdef GRASP_HAVE_MPI
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  mpi_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
  GRASP_FAIL("train: started by an MPI launcher (mpirun), but this grasp was built without MPI "
             "(install libopenmpi-dev, scripts/setup.sh does, and rebuild)");
#endif
}

ProcessGroup::~ProcessGroup() {
#ifdef GRASP_HAVE_MPI
  if (mpi_) MPI_Finalize();
#endif
}

void ProcessGroup::sum(float* values, size_t n) { collective(values, n, Kind::floats, Op::sum); }
void ProcessGroup::sum(double* values, size_t n) { collective(values, n, Kind::doubles, Op::sum); }
void ProcessGroup::broadcast(float* values, size_t n) { collective(values, n, Kind::floats, Op::broadcast); }
void ProcessGroup::broadcast(double* values, size_t n) { collective(values, n, Kind::doubles, Op::broadcast); }

void ProcessGroup::collective(void* values, size_t n, Kind kind, Op op) {
  if (!distributed() || n == 0) return;
#ifdef GRASP_HAVE_MPI
  Timed t{collective_seconds_};
  const MPI_Datatype type = kind == Kind::floats ? MPI_FLOAT : MPI_DOUBLE;
  if (op == Op::sum) MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(n), type, MPI_SUM, MPI_COMM_WORLD);
  else MPI_Bcast(values, static_cast<int>(n), type, 0, MPI_COMM_WORLD);
#else
  (void)values, (void)kind, (void)op;
#endif
}

bool ProcessGroup::any(bool local) {
  if (!distributed()) return local;
  double v = local ? 1.0 : 0.0;
  sum(&v, 1);
  return v > 0;
}

double ProcessGroup::take_collective_seconds() {
  const double s = collective_seconds_;
  collective_seconds_ = 0;
  return s;
}

void ProcessGroup::abort(const std::string& line, int exit_code) {
  // Rank 0 speaks first: an error every rank meets (a bad configuration) is one line, rank 0's,
  // since its abort ends the others while they wait; a rank alone in its error speaks after 2 s.
  if (rank_ != 0) {
    std::this_thread::sleep_for(std::chrono::seconds(2));
    std::fprintf(stderr, "%s (rank %d of %d)\n", line.c_str(), rank_, size_);
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
#ifdef GRASP_HAVE_MPI
  if (mpi_) MPI_Abort(MPI_COMM_WORLD, exit_code);
#endif
  std::_Exit(exit_code);
}

}  // namespace grasp::train
