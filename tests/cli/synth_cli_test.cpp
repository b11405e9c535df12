// Runs `grasp synth`: the files it writes and its progress in a log (one line per image, no '\r').
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "support/cli_run.h"

TEST(SynthCli, WritesCornellFilesAndOneProgressLinePerImageWhenNotATerminal) {
  namespace fs = std::filesystem;
  const grasp::testing::Scratch s("synth_cli");
  const fs::path out = s.dir / "data";
  const auto r = grasp::testing::run_grasp(s, "synth --out " + out.string() + " --n 3 --seed 5");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"pcd0100r.png", "pcd0100d.tiff", "pcd0100cpos.txt", "pcd0102cneg.txt"})
    EXPECT_TRUE(fs::exists(out / "01" / f)) << f;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "stderr is a file here, not a terminal";
  EXPECT_NE(r.err.find("[1/3] pcd0100:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[3/3] pcd0102:"), std::string::npos) << r.err;
  int lines = 0;
  for (char c : r.err) lines += c == '\n';
  EXPECT_EQ(lines, 3) << r.err;
  EXPECT_NE(r.out.find("synth: 3 images"), std::string::npos) << r.out;
}
