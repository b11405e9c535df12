// `grasp bench --onnx`: inference time of one model in our engine, OpenCV DNN and ONNX Runtime, same input, one run.
#pragma once
#include <string>
#include <vector>

namespace grasp::bench {

struct OnnxBenchOptions {
  std::string checkpoint;          // any file load_model reads; empty: a GI-NNet RGB-D with PyTorch's initialisation
  std::vector<int> batches{1, 8};
  int size = 224;
  int warmup = 1, repeats = 5;
  int threads = 2;                 // for all three
  std::string node_modules;        // holds onnxruntime-node; empty: $GRASP_NODE_MODULES, else npm/node_modules beside the binary
  std::string ort_script;          // empty: $GRASP_ORT_SCRIPT, else ort_run.js beside the binary
};

struct OnnxBenchRow {
  int batch = 1;
  double ours_ms = 0, opencv_ms = 0;
  double ort_ms = -1;              // -1: ONNX Runtime not available (see ort_note)
  double max_abs_diff_opencv = 0;  // largest output difference to our forward
};

struct OnnxBenchResult {
  std::string model, cpu, ort_version, ort_note;
  int threads = 0, repeats = 0, size = 0;
  std::vector<OnnxBenchRow> rows;
};

// Throws grasp::Error for bad options; progress on stderr.
OnnxBenchResult run_onnx_bench(const OnnxBenchOptions& options);
std::string format_onnx_bench_table(const OnnxBenchResult& r);
// ginnet_infer_ms, opencv_dnn_infer_ms, onnxruntime_infer_ms (batch 1), the same with _b8 (or _bN)
// for the other batches, and every row in full under "rows".
std::string format_onnx_bench_json(const OnnxBenchResult& r);

}  // namespace grasp::bench
