// One run directory, one training: RunFiles holds run_dir/.lock, a second holder is refused naming the pid.
#include <gtest/gtest.h>
#include <unistd.h>

#include <optional>
#include <string>

#include "common/check.h"
#include "support/cli_run.h"
#include "train/run_files.h"

using grasp::testing::Scratch;

TEST(RunLock, ASecondRunOnTheDirectoryIsRefusedNamingTheHolderUntilItEnds) {
  const Scratch tmp("run_lock");
  std::optional<grasp::train::RunFiles> first;
  first.emplace(tmp.dir);
  EXPECT_EQ(grasp::testing::slurp(tmp.dir / ".lock"), std::to_string(::getpid()) + "\n");
  try {
    grasp::train::RunFiles second(tmp.dir);
    ADD_FAILURE() << "a second RunFiles on a locked run directory must throw";
  } catch (const grasp::RuntimeFailure& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("is in use by another grasp train, pid " + std::to_string(::getpid())), std::string::npos) << msg;
    EXPECT_NE(msg.find((tmp.dir / ".lock").string()), std::string::npos) << msg;
  }
  first.reset();  // the run ends: the lock file stays, its lock is released
  EXPECT_TRUE(std::filesystem::exists(tmp.dir / ".lock"));
  grasp::train::RunFiles again(tmp.dir);
}
