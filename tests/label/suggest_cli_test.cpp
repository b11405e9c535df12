// `grasp suggest` end to end with the committed model: the same seed gives the same ranked list, only
// unlabelled images are ranked (scores never rise down the list), `grasp label --order` lists them
// first in that order, and a folder with nothing to suggest is one error line.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "data/fixture_dataset.h"
#include "label/http_client.h"
#include "label/suggest_run.h"
#include "support/cli_run.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace grasp;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::slurp;

namespace {

std::string suggest(const fs::path& data, const fs::path& out, int seed) {
  return "suggest --checkpoint " + (fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors").string() +
         " --data " + data.string() + " --n 3 --crop center --json " + out.string() + " --seed " + std::to_string(seed);
}

}  // namespace

TEST(SuggestCli, RanksTheUnlabelledImagesTheSameWayForASeedAndLabelListsThemFirst) {
  Scratch s("suggest_cli");
  grasp::testing::write_cornell_fixture(s.dir / "data", 6);
  const std::set<std::string> unlabelled = {"01/pcd0102", "02/pcd0103", "01/pcd0104", "02/pcd0105"};
  for (const std::string& id : unlabelled) fs::remove(s.dir / "data" / (id + "cpos.txt"));
  const CliRun a = run_grasp(s, suggest(s.dir / "data", s.dir / "a.json", 3));
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.out.find("the 3 of 4 unlabelled images to label next (2 labelled"), std::string::npos) << a.out;
  const CliRun b = run_grasp(s, suggest(s.dir / "data", s.dir / "b.json", 3));
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(slurp(s.dir / "a.json"), slurp(s.dir / "b.json"));
  EXPECT_EQ(a.out, b.out);

  const json j = json::parse(slurp(s.dir / "a.json"));
  // ginnet_cornell75 was trained with a mirror and +-15 degrees (configs/ginnet_cornell75.yaml): its views
  EXPECT_EQ(j["views"], json::parse(R"(["identity", "mirror", "tilt+15", "tilt-15"])"));
  ASSERT_EQ(j["images"].size(), 3u);
  std::set<std::string> ids;
  for (size_t k = 0; k < 3; ++k) {
    const json& e = j["images"][k];
    EXPECT_EQ(e["rank"], k + 1);
    EXPECT_TRUE(unlabelled.count(e["id"].get<std::string>())) << e["id"];
    ids.insert(e["id"].get<std::string>());
    EXPECT_GE(e["uncertainty"].get<double>(), 0.0);
    EXPECT_LE(e["uncertainty"].get<double>(), 1.0);
    if (k > 0) {
      EXPECT_LE(e["score"].get<double>(), j["images"][k - 1]["score"].get<double>() + 1e-12);
    }
  }
  EXPECT_EQ(ids.size(), 3u);

#ifdef GRASP_HAVE_HTTPLIB  // grasp label --order: the ranked images first, in their order.
  label::ServerOptions o;
  o.data = s.dir / "data";
  o.order = label::read_suggestions(s.dir / "a.json");
  grasp::testing::RunningServer server(o);
  const json list = json::parse(grasp::testing::body_of(server.request("GET", "/api/images")));
  EXPECT_EQ(list["ordered"], true);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(list["images"][k]["id"], j["images"][k]["id"]);
    EXPECT_EQ(list["images"][k]["rank"], k + 1);
  }
  EXPECT_EQ(list["images"][3]["rank"], nullptr);
#endif
}

TEST(SuggestCli, NothingToSuggestAndABadOrderFileAreOneErrorLine) {
  Scratch s("suggest_cli_bad");
  grasp::testing::write_cornell_fixture(s.dir / "data", 2);
  grasp::testing::expect_one_line_error(run_grasp(s, suggest(s.dir / "data", s.dir / "a.json", 1)), "is labelled");
#ifdef GRASP_HAVE_HTTPLIB
  grasp::testing::write_text(s.dir / "bad.json", "{\"images\": [{\"id\": 3}]}");
  grasp::testing::expect_one_line_error(
      run_grasp(s, "label --data " + (s.dir / "data").string() + " --order " + (s.dir / "bad.json").string()),
      "bad.json");
#endif
}
