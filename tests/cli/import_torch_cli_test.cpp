// `grasp import-torch` end to end on the released PyTorch files, and eval / predict / info taking them as --checkpoint.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/safetensors.h"
#include "support/cli_run.h"
#include "support/shared.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::slurp;

size_t lines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

// The first `n` bytes of `from`, written to `to` (a truncated download).
void write_prefix(const fs::path& from, const fs::path& to, size_t n) {
  std::ifstream in(from, std::ios::binary);
  std::string bytes(n, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  std::ofstream(to, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(in.gcount()));
}

}  // namespace

// Both released files: three summary lines, tensors bit-identical to the shared conversion, our
// checkpoint metadata (the architecture) stored beside them.
TEST(ImportTorchCli, ConvertsBothReleasedFilesBitIdentical) {
  struct Case {
    const char *original, *converted, *first, *second, *arch;
  };
  const Case cases[] = {
      {"weights/original/ginnet_epoch_06_iou_0.99", "weights/ginnet_authors_epoch06.safetensors",
       "PyTorch zip archive, a pickled inference.models.GINNet.GenerativeInceptionNN: 130 tensors (120 F32, 10 I64)",
       "architecture ginnet (channel size 32, 4 input channels), guessed from the tensor names: loads strictly, 592,300 "
       "parameters",
       "ginnet"},
      {"weights/original/grconvnet3_ch16_epoch_30_iou_0.97", "weights/grconvnet3_ch16_epoch30.safetensors",
       "PyTorch legacy stream, a pickled inference.models.grconvnet3.GenerativeResnet: 115 tensors (100 F32, 15 I64)",
       "architecture grconvnet (channel size 16, 4 input channels), guessed from the tensor names: loads strictly, "
       "479,156 parameters",
       "grconvnet"},
  };
  Scratch s("import_torch");
  for (const Case& c : cases) {
    GRASP_SHARED_FILE(original, c.original);
    GRASP_SHARED_FILE(converted, c.converted);
    const fs::path out = s.dir / "w.safetensors";
    const CliRun r = run_grasp(s, "import-torch " + original.string() + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(lines(r.out), 3u) << r.out;
    EXPECT_NE(r.out.find(c.first), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(c.second), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("import-torch: wrote " + out.string()), std::string::npos) << r.out;
    const grasp::SafeTensorsFile got = grasp::read_safetensors(out), want = grasp::read_safetensors(converted);
    ASSERT_EQ(got.tensors.size(), want.tensors.size());
    for (const auto& [name, t] : want.tensors) {
      ASSERT_TRUE(got.contains(name)) << name;
      EXPECT_EQ(got.at(name).dtype, t.dtype) << name;
      EXPECT_EQ(got.at(name).shape, t.shape) << name;
      EXPECT_TRUE(got.at(name).bytes == t.bytes) << name;
    }
    EXPECT_EQ(got.metadata.at("format"), "ginnet.cpp/checkpoint-1");
    EXPECT_EQ(nlohmann::json::parse(got.metadata.at("model"))["arch"], c.arch);
    EXPECT_EQ(got.metadata.at("source"), original.string());
  }
}

// eval and predict give the same results from the original file as from the converted safetensors;
// info describes it.
TEST(ImportTorchCli, EvalPredictAndInfoTakeTheOriginalFile) {
  GRASP_SHARED_FILE(data, "data/cornell");
  GRASP_SHARED_FILE(gi_pt, "weights/original/ginnet_epoch_06_iou_0.99");
  GRASP_SHARED_FILE(gi_st, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(gr_pt, "weights/original/grconvnet3_ch16_epoch_30_iou_0.97");
  GRASP_SHARED_FILE(gr_st, "weights/grconvnet3_ch16_epoch30.safetensors");
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  Scratch s("import_torch_eval");
  const fs::path json = s.dir / "eval.json";
  const CliRun r = run_grasp(s, "eval --checkpoint " + gi_pt.string() + " --checkpoint " + gi_st.string() +
                                    " --checkpoint " + gr_pt.string() + " --checkpoint " + gr_st.string() + " --data " +
                                    data.string() + " --split fold:1/5 --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  // A released file's row keeps its whole name (its ".99" is no extension).
  EXPECT_NE(r.out.find("| ginnet_epoch_06_iou_0.99 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| ginnet_authors_epoch06 |"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  ASSERT_EQ(j.size(), 4u);
  for (size_t m : {0u, 2u}) {
    EXPECT_EQ(j[m]["images"], 15);
    EXPECT_EQ(j[m]["correct"], j[m + 1]["correct"]);
    EXPECT_EQ(j[m]["per_image"], j[m + 1]["per_image"]);  // every decision, IoU and grasp, exactly
  }

  for (const fs::path& w : {gi_pt, gi_st}) {
    const CliRun p = run_grasp(s, "predict --checkpoint " + w.string() + " --rgb " + rgb.string() + " --depth " +
                                      depth.string() + " --top-k 3 --json " + (s.dir / (w.filename().string() + ".json")).string());
    ASSERT_EQ(p.code, 0) << p.err;
  }
  const auto a = nlohmann::json::parse(slurp(s.dir / (gi_pt.filename().string() + ".json")));
  const auto b = nlohmann::json::parse(slurp(s.dir / (gi_st.filename().string() + ".json")));
  EXPECT_EQ(a["arch"], "ginnet");
  ASSERT_FALSE(a["grasps"].empty());
  EXPECT_EQ(a["grasps"], b["grasps"]);

  const CliRun info = run_grasp(s, "info --checkpoint " + gr_pt.string() + " --json --input-size 64");
  ASSERT_EQ(info.code, 0) << info.err;
  const auto ij = nlohmann::json::parse(info.out);
  EXPECT_EQ(ij["arch"], "grconvnet");
  EXPECT_EQ(ij["total_params"], 479156);
}

// Bad input: exit code 2 and one line, from import-torch and from eval.
TEST(ImportTorchCli, BadFilesExitTwoWithOneLine) {
  GRASP_SHARED_FILE(gi_pt, "weights/original/ginnet_epoch_06_iou_0.99");
  GRASP_SHARED_FILE(gr_pt, "weights/original/grconvnet3_ch16_epoch_30_iou_0.97");
  GRASP_SHARED_FILE(gi_st, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("import_torch_bad");
  const fs::path cut_zip = s.dir / "cut_zip", cut_legacy = s.dir / "cut_legacy", out = s.dir / "w.safetensors";
  write_prefix(gi_pt, cut_zip, fs::file_size(gi_pt) / 2);
  write_prefix(gr_pt, cut_legacy, fs::file_size(gr_pt) / 2);
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"import-torch " + cut_zip.string() + " --out " + out.string(),
       "truncated or not a zip archive: no end-of-central-directory record"},
      {"import-torch " + cut_legacy.string() + " --out " + out.string(), "truncated: storage '"},
      {"eval --checkpoint " + cut_legacy.string() + " --data " + s.dir.string(), "truncated: storage '"},
      {"import-torch " + gi_st.string() + " --out " + out.string(), "not a PyTorch file (expected a zip archive"},
      {"import-torch " + gi_pt.string() + " --arch grconvnet --out " + out.string(),
       "holds a 'ginnet' model (its parameter names), not a 'grconvnet' one"},
      {"import-torch " + gi_pt.string() + " --out " + gi_pt.string(), "--out: expected a file other than the input"},
  };
  for (const Case& c : cases) {
    const CliRun r = run_grasp(s, c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1u) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("grasp: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args << ": nothing is written on an error";
  }
  // --no-verify writes a file whose architecture is unchecked.
  const CliRun r = run_grasp(s, "import-torch " + gi_pt.string() + " --arch grconvnet --no-verify --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("architecture not checked (--no-verify)"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out));
}
