// grasp label's HTTP API against the server on a loopback port chosen at run time: list, images, labels
// read and saved, suggestions; refused: path traversal (../, absolute, encoded, symlinks), oversized and
// malformed bodies, a missing token, a foreign Host; each refusal is a 4xx and one log line.
#include <gtest/gtest.h>

#ifdef GRASP_HAVE_HTTPLIB

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "app/frame_settings.h"
#include "data/fixture_dataset.h"
#include "label/http_client.h"
#include "nn/checkpoint.h"
#include "support/cli_run.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace grasp;
using grasp::testing::body_of;
using grasp::testing::RunningServer;
using grasp::testing::Scratch;
using grasp::testing::slurp;
using grasp::testing::status_of;

namespace {

// DIR/01/pcd0100, 02/pcd0101, 01/pcd0102 labelled; 02/pcd0103 not, and without depth.
label::ServerOptions fixture(const Scratch& s) {
  grasp::testing::write_cornell_fixture(s.dir / "data", 4);
  fs::remove(s.dir / "data/02/pcd0103cpos.txt");
  fs::remove(s.dir / "data/02/pcd0103d.tiff");
  label::ServerOptions o;
  o.data = s.dir / "data";
  return o;
}

const std::string kLabels = R"({"positive": [[[200, 135], [300, 135], [300, 165], [200, 165]]],
                                "negative": [[[400.5, 290], [450.5, 290], [450.5, 310], [400.5, 310]]]})";

// Expects `answer` to be `status` with a JSON {"error"} and exactly one new log line naming the status.
void expect_refused(RunningServer& server, const std::string& answer, int status, size_t& lines, const std::string& what) {
  EXPECT_EQ(status_of(answer), status) << what << "\n" << answer.substr(0, 300);
  const json body = json::parse(body_of(answer), nullptr, false);
  EXPECT_TRUE(body.is_object() && body.contains("error")) << what << ": " << body_of(answer).substr(0, 200);
  const auto log = server.log_of_at_least(lines + 1);
  ASSERT_EQ(log.size(), lines + 1) << what;
  EXPECT_NE(log.back().find("grasp label: " + std::to_string(status)), std::string::npos) << log.back();
  lines = log.size();
}

}  // namespace

TEST(LabelServer, ListsTheImagesWithTheirStatusAndServesThePage) {
  Scratch s("label_server_list");
  RunningServer server(fixture(s));
  const std::string answer = server.request("GET", "/api/images");
  ASSERT_EQ(status_of(answer), 200) << answer;
  const json list = json::parse(body_of(answer));
  ASSERT_EQ(list["images"].size(), 4u);
  EXPECT_EQ(list["labelled"], 3);
  EXPECT_EQ(list["unlabelled"], 1);
  EXPECT_EQ(list["model"], false);
  EXPECT_EQ(list["images"][0]["id"], "01/pcd0100");
  EXPECT_EQ(list["images"][0]["positives"], 3);
  EXPECT_EQ(list["images"][3]["id"], "02/pcd0103");
  EXPECT_EQ(list["images"][3]["labelled"], false);
  EXPECT_EQ(list["images"][3]["depth"], false);
  for (const char* asset : {"/", "/page.js", "/page.css"}) EXPECT_EQ(status_of(server.request("GET", asset)), 200) << asset;
  EXPECT_NE(body_of(server.request("GET", "/")).find("<canvas id=\"canvas\""), std::string::npos);
  EXPECT_TRUE(server.log().empty());
}

TEST(LabelServer, ServesAnImageAsItsFileAndTheDepthViewAsAPng) {
  Scratch s("label_server_image");
  RunningServer server(fixture(s));
  const std::string rgb = server.request("GET", "/api/image?id=01/pcd0100&view=rgb");
  ASSERT_EQ(status_of(rgb), 200);
  EXPECT_EQ(body_of(rgb), slurp(s.dir / "data/01/pcd0100r.png"));
  const std::string depth = body_of(server.request("GET", "/api/image?id=01/pcd0100&view=depth"));
  EXPECT_EQ(depth.substr(1, 3), "PNG");
  size_t lines = 0;
  expect_refused(server, server.request("GET", "/api/image?id=02/pcd0103&view=depth"), 404, lines, "no depth file");
  expect_refused(server, server.request("GET", "/api/image?id=01/pcd0100&view=x"), 400, lines, "unknown view");
  expect_refused(server, server.request("GET", "/api/image"), 400, lines, "no id");
}

TEST(LabelServer, LabelsPutAreWrittenReadBackAndServedAgain) {
  Scratch s("label_server_labels");
  RunningServer server(fixture(s));
  const std::string original = slurp(s.dir / "data/01/pcd0100cpos.txt");
  const std::string put = server.request("PUT", "/api/labels?id=01/pcd0100", kLabels);
  ASSERT_EQ(status_of(put), 200) << put;
  const json written = json::parse(body_of(put));
  EXPECT_EQ(written["positive"], json::parse(kLabels)["positive"]);
  EXPECT_EQ(written["negative"], json::parse(kLabels)["negative"]);
  EXPECT_EQ(written["backups"].size(), 1u);
  EXPECT_EQ(slurp(s.dir / "data/01/pcd0100cpos.txt"), "200.000 135.000\n300.000 135.000\n300.000 165.000\n200.000 165.000\n");
  EXPECT_EQ(slurp(s.dir / "data/01/pcd0100cpos.txt.bak"), original);
  const json got = json::parse(body_of(server.request("GET", "/api/labels?id=01/pcd0100")));
  EXPECT_EQ(got["positive"], written["positive"]);
  // An unlabelled image becomes labelled.
  ASSERT_EQ(status_of(server.request("PUT", "/api/labels?id=02/pcd0103", kLabels)), 200);
  EXPECT_EQ(json::parse(body_of(server.request("GET", "/api/images")))["labelled"], 4);
  EXPECT_FALSE(fs::exists(s.dir / "data/02/pcd0103cpos.txt.bak"));

  size_t lines = 0;
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", "{not json"), 400, lines, "not JSON");
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", R"({"positive": []})"), 400, lines, "no negative key");
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", R"({"positive": [[[1, 2]]], "negative": []})"), 400,
                 lines, "3 corners missing");
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", R"({"positive": [[[1,1],[1,1],[1,1],[1,1]]], "negative": []})"),
                 422, lines, "no area");
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", std::string(400000, '[') + std::string(400000, ']')),
                 400, lines, "deeply nested");
  expect_refused(server, server.request("POST", "/api/labels?id=01/pcd0100", kLabels), 404, lines, "POST is no route");
  EXPECT_EQ(json::parse(body_of(server.request("GET", "/api/labels?id=01/pcd0100")))["positive"], written["positive"]);
}

TEST(LabelServer, PathTraversalInEveryFormIsRefusedAndNothingOutsideIsTouched) {
  Scratch s("label_server_traversal");
  label::ServerOptions o = fixture(s);
  std::ofstream(s.dir / "outside.txt") << "keep me\n";
  fs::create_symlink(s.dir / "outside.txt", s.dir / "data/01/pcd0102cneg.txt");  // a label file linked out
  RunningServer server(o);
  size_t lines = 0;
  const std::vector<std::string> targets = {
      "/api/labels?id=../outside",
      "/api/labels?id=01/../../outside",
      "/api/labels?id=%2e%2e%2foutside",
      "/api/labels?id=%2E%2E/%2E%2E/outside",
      "/api/labels?id=..%252foutside",
      "/api/labels?id=" + (s.dir / "outside").string(),
      "/api/labels?id=%2Fetc%2Fpasswd",
      "/api/labels?id=01/pcd0100%00",
      "/api/image?id=../../../../etc/passwd&view=rgb",
      "/../../../../etc/passwd",
      "/%2e%2e/%2e%2e/etc/passwd",
      "/api/../../outside.txt",
      "/data/01/pcd0100cpos.txt",
  };
  for (const std::string& t : targets) expect_refused(server, server.request("GET", t), 404, lines, t);
  expect_refused(server, server.request("PUT", "/api/labels?id=../outside", kLabels), 404, lines, "PUT ../");
  expect_refused(server, server.request("PUT", "/api/labels?id=%2e%2e%2foutside", kLabels), 404, lines, "PUT encoded");
  // The image whose cneg file is a link out: neither read nor written.
  expect_refused(server, server.request("GET", "/api/labels?id=01/pcd0102"), 500, lines, "GET through a link");
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0102", kLabels), 422, lines, "PUT through a link");
  EXPECT_EQ(slurp(s.dir / "outside.txt"), "keep me\n");
  EXPECT_FALSE(fs::exists(s.dir / "outsidecpos.txt"));
  EXPECT_FALSE(fs::exists(s.dir / "outside.txt.bak"));
}

TEST(LabelServer, OversizedAndMalformedRequestsAreRefusedAndTheServerGoesOn) {
  Scratch s("label_server_limits");
  label::ServerOptions o = fixture(s);
  o.max_body_bytes = 64 * 1024;
  RunningServer server(o);
  size_t lines = 0;
  expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", std::string(200 * 1024, ' ')), 413, lines,
                 "200 KiB body");
  EXPECT_EQ(status_of(grasp::testing::raw_http(server.port(), "GARBAGE\r\n\r\n")), 400);
  EXPECT_EQ(server.log_of_at_least(lines + 1).size(), ++lines);
  EXPECT_EQ(status_of(grasp::testing::raw_http(server.port(), "GET /api/images HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
                                                            std::string(20000, 'X') + ": y\r\n\r\n")),
            400);  // a header line beyond httplib's limit
  EXPECT_EQ(server.log_of_at_least(lines + 1).size(), ++lines);
  grasp::testing::raw_http(server.port(), "PUT /api/labels?id=01/pcd0100 HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 50\r\n\r\n{");
  EXPECT_EQ(status_of(server.request("GET", "/api/images")), 200) << "still serving";
  EXPECT_EQ(slurp(s.dir / "data/01/pcd0100cpos.txt").empty(), false);
}

TEST(LabelServer, WithATokenEveryRequestNeedsItAndWithoutOneOnlyALoopbackHostIsServed) {
  Scratch s("label_server_token");
  label::ServerOptions o = fixture(s);
  o.token = label::random_token();
  ASSERT_EQ(o.token.size(), 32u);
  EXPECT_NE(o.token, label::random_token());
  {
    RunningServer server(o);
    size_t lines = 0;
    expect_refused(server, server.request("GET", "/api/images"), 403, lines, "no token");
    expect_refused(server, server.request("GET", "/"), 403, lines, "the page without the token");
    expect_refused(server, server.request("GET", "/api/images?token=" + std::string(32, '0')), 403, lines, "wrong token");
    expect_refused(server, server.request("PUT", "/api/labels?id=01/pcd0100", kLabels), 403, lines, "PUT without it");
    EXPECT_EQ(status_of(server.request("GET", "/api/images?token=" + o.token)), 200);
    EXPECT_EQ(status_of(server.request("GET", "/api/images", "", "X-Grasp-Token: " + o.token + "\r\n")), 200);
  }
  o.token.clear();
  RunningServer open(o);
  size_t lines = 0;
  const std::string rebinding = grasp::testing::raw_http(open.port(), "GET /api/images HTTP/1.1\r\nHost: evil.example:8080\r\n\r\n");
  expect_refused(open, rebinding, 403, lines, "a foreign Host");
  EXPECT_EQ(status_of(grasp::testing::raw_http(open.port(), "GET /api/images HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")), 200);
}

TEST(LabelServer, SuggestionsAreTheModelsTopKGraspsAndAbsentWithoutAModel) {
  Scratch s("label_server_suggest");
  label::ServerOptions o = fixture(s);
  {
    RunningServer server(o);
    size_t lines = 0;
    expect_refused(server, server.request("GET", "/api/suggestions?id=01/pcd0100"), 404, lines, "no model");
  }
  o.model = nn::load_model(fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors");
  app::FrameSettings settings;
  settings.crop = "center";
  settings.top_k = 3;
  settings.threshold = 0.05;
  o.frame = app::frame_options(settings);
  RunningServer server(o);
  const std::string answer = server.request("GET", "/api/suggestions?id=01/pcd0100");
  ASSERT_EQ(status_of(answer), 200) << answer;
  const json s1 = json::parse(body_of(answer));
  ASSERT_GE(s1["grasps"].size(), 1u);
  EXPECT_LE(s1["grasps"].size(), 3u);
  EXPECT_EQ(s1["grasps"][0]["corners"].size(), 4u);
  EXPECT_GE(s1["grasps"][0]["quality"].get<double>(), s1["grasps"].back()["quality"].get<double>());
  EXPECT_EQ(json::parse(body_of(server.request("GET", "/api/images")))["model"], true);
  // An RGB-D model on an image without depth: refused, named.
  size_t lines = 0;
  expect_refused(server, server.request("GET", "/api/suggestions?id=02/pcd0103"), 422, lines, "no depth");
}
#else
#include "support/shared.h"

// Built without cpp-httplib there is no server to test: skipped, failed where everything must run (CI).
TEST(LabelServer, NeedsCppHttplib) {
  if (grasp::testing::shared_required()) FAIL() << "GRASP_REQUIRE_SHARED=1 but grasp label was built without cpp-httplib";
  GTEST_SKIP() << "grasp label was built without cpp-httplib (apt-get install libcpp-httplib-dev, reconfigure)";
}
#endif  // GRASP_HAVE_HTTPLIB
