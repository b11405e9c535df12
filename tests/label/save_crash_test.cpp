// A save killed between writing and renaming (GRASP_FAULT: SIGKILL half-way through writing
// pcdNNNNcpos.txt) leaves the image's old label files intact; the next `grasp label` removes the
// leftover temporary and serves the old labels.
#include <gtest/gtest.h>

#ifdef GRASP_HAVE_HTTPLIB

#include <chrono>
#include <filesystem>
#include <regex>
#include <thread>

#include <nlohmann/json.hpp>

#include "data/fixture_dataset.h"
#include "label/http_client.h"
#include "support/child_process.h"
#include "support/cli_run.h"

namespace fs = std::filesystem;
using namespace grasp;
using grasp::testing::ChildProcess;
using grasp::testing::Scratch;
using grasp::testing::slurp;
using grasp::testing::status_of;

namespace {

// The port `grasp label` printed in `out` ("open http://127.0.0.1:PORT/"), waiting up to 60 s; 0 if none.
int wait_for_port(ChildProcess& child, const fs::path& out) {
  const std::regex url("open http://127\\.0\\.0\\.1:([0-9]+)/");
  for (int i = 0; i < 600 && child.running(); ++i) {
    std::smatch m;
    const std::string text = slurp(out);
    if (std::regex_search(text, m, url)) return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return 0;
}

size_t temporaries(const fs::path& dir) {
  size_t n = 0;
  for (const auto& f : fs::directory_iterator(dir)) n += f.path().filename().string().find(".tmp") != std::string::npos;
  return n;
}

}  // namespace

TEST(LabelSaveCrash, AKillBetweenWriteAndRenameLeavesTheOldFilesIntact) {
  Scratch s("label_crash");
  grasp::testing::write_cornell_fixture(s.dir / "data", 2);
  const fs::path cpos = s.dir / "data/01/pcd0100cpos.txt", cneg = s.dir / "data/01/pcd0100cneg.txt";
  grasp::testing::write_text(cneg, "400 300\n450 300\n450 320\n400 320\n");
  const std::string old_pos = slurp(cpos), old_neg = slurp(cneg);
  const std::string body = R"({"positive": [[[200, 135], [300, 135], [300, 165], [200, 165]]], "negative": []})";
  {
    ChildProcess child({GRASP_BINARY, "label", "--data", (s.dir / "data").string(), "--port", "0"},
                       {{"GRASP_FAULT", "pcd0100cpos.txt:1"}}, s.dir / "out.txt", s.dir / "err.txt");
    const int port = wait_for_port(child, s.dir / "out.txt");
    ASSERT_GT(port, 0) << slurp(s.dir / "out.txt") << slurp(s.dir / "err.txt");
    const std::string answer = grasp::testing::raw_http(
        port, "PUT /api/labels?id=01/pcd0100 HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
    EXPECT_EQ(status_of(answer), 0) << "the save must not have answered: " << answer;
    for (int i = 0; i < 100 && child.running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_EQ(child.stop(SIGKILL, 1), -SIGKILL) << "killed by the fault point";
  }
  EXPECT_EQ(slurp(cpos), old_pos);
  EXPECT_EQ(slurp(cneg), old_neg) << "cneg is not renamed before cpos is written whole";
  EXPECT_EQ(temporaries(s.dir / "data/01"), 2u) << "cneg's whole and cpos's half-written temporary, neither renamed";

  // The next start removes the leftover and serves the old labels; a save then goes through.
  label::ServerOptions o;
  o.data = s.dir / "data";
  grasp::testing::RunningServer server(o);
  EXPECT_EQ(temporaries(s.dir / "data/01"), 0u);
  const auto labels = nlohmann::json::parse(grasp::testing::body_of(server.request("GET", "/api/labels?id=01/pcd0100")));
  EXPECT_EQ(labels["positive"].size(), 3u);
  EXPECT_EQ(labels["negative"].size(), 1u);
  ASSERT_EQ(status_of(server.request("PUT", "/api/labels?id=01/pcd0100", body)), 200);
  EXPECT_EQ(slurp(cpos), "200.000 135.000\n300.000 135.000\n300.000 165.000\n200.000 165.000\n");
  EXPECT_EQ(slurp(cpos.string() + ".bak"), old_pos);
}
#else
#include "support/shared.h"

// Built without cpp-httplib there is no server to test: skipped, failed where everything must run (CI).
TEST(LabelSaveCrash, NeedsCppHttplib) {
  if (grasp::testing::shared_required()) FAIL() << "GRASP_REQUIRE_SHARED=1 but grasp label was built without cpp-httplib";
  GTEST_SKIP() << "grasp label was built without cpp-httplib (apt-get install libcpp-httplib-dev, reconfigure)";
}
#endif  // GRASP_HAVE_HTTPLIB
