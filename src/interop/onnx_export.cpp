// ONNX export: traces the eval forward, maps each traced op to ONNX nodes, names weights by their state-dict keys.
#include "interop/onnx_export.h"

#include <onnx/checker.h>
#include <onnx/onnx_pb.h>

#include <functional>
#include <unordered_map>
#include <unordered_set>

#include "autograd/grad_mode.h"
#include "autograd/trace.h"
#include "common/check.h"
#include "common/safetensors.h"

namespace grasp::interop {

using namespace grasp::nn;

namespace {

using ag::TracedOp;
using onnx::AttributeProto;
using onnx::NodeProto;
using onnx::TensorProto;

const char* const kOutputNames[4] = {"pos", "cos", "sin", "width"};

struct Traced {
  std::vector<TracedOp> ops;
  Tensor input;
  std::vector<Tensor> outputs;  // pos, cos, sin, width
};

// The eval forward of `model` on zeros [batch, C, H, W], every op noted.
Traced trace_forward(GraspModel& model, int64_t batch, const OnnxExportOptions& o) {
  const bool was_training = model.is_training();
  model.eval();
  Traced t;
  t.input = Tensor::zeros({batch, model.config.input_channels, o.height, o.width});
  {
    ag::NoGradGuard no_grad;
    ag::OpTrace trace;
    GraspOutput out = model.forward(t.input);
    t.outputs = {out.pos, out.cos, out.sin, out.width};
    t.ops = std::move(trace.ops);
  }
  model.train(was_training);
  return t;
}

// Index of the op that produced each value (the last note wins: an op made of others notes last).
std::unordered_map<const ag::TensorImpl*, size_t> producers(const Traced& t) {
  std::unordered_map<const ag::TensorImpl*, size_t> p;
  for (size_t i = 0; i < t.ops.size(); ++i) p[t.ops[i].output.impl()] = i;
  return p;
}

// The ops the outputs depend on, in trace order.
std::vector<size_t> needed_ops(const Traced& t, const std::unordered_map<const ag::TensorImpl*, size_t>& producer) {
  std::vector<char> needed(t.ops.size(), 0);
  std::vector<const ag::TensorImpl*> stack;
  for (const Tensor& out : t.outputs) stack.push_back(out.impl());
  while (!stack.empty()) {
    const ag::TensorImpl* v = stack.back();
    stack.pop_back();
    auto it = producer.find(v);
    if (it == producer.end() || needed[it->second]) continue;
    needed[it->second] = 1;
    for (const Tensor& in : t.ops[it->second].inputs)
      if (in.defined()) stack.push_back(in.impl());
  }
  std::vector<size_t> order;
  for (size_t i = 0; i < needed.size(); ++i)
    if (needed[i]) order.push_back(i);
  return order;
}

// With a dynamic batch every value must be [k·N, rest...] with the same rest at N = 1 and N = 2,
// and every constant the same at both sizes.
void check_batch_scaling(const Traced& one, const Traced& two, const std::vector<size_t>& order) {
  GRASP_CHECK(one.ops.size() == two.ops.size(), "export --dynamic-batch: the forward runs ", one.ops.size(),
              " ops at batch 1 but ", two.ops.size(), " at batch 2; export with a fixed batch");
  const auto prod_one = producers(one), prod_two = producers(two);
  for (size_t i : order) {
    const TracedOp& a = one.ops[i];
    const TracedOp& b = two.ops[i];
    GRASP_CHECK(a.op == b.op && a.inputs.size() == b.inputs.size(), "export --dynamic-batch: op #", i, " is ", a.op,
                " at batch 1 but ", b.op, " at batch 2; export with a fixed batch");
    Shape sa = a.output.shape(), sb = b.output.shape();
    const bool scales = !sa.empty() && sa.size() == sb.size() && sb[0] == 2 * sa[0] &&
                        std::equal(sa.begin() + 1, sa.end(), sb.begin() + 1);
    GRASP_CHECK(scales, "export --dynamic-batch: op #", i, " (", a.op, ") gives ", sa, " at batch 1 and ", sb,
                " at batch 2, not [k·N, ...]; export with a fixed batch");
    for (size_t k = 0; k < a.inputs.size(); ++k) {
      const Tensor& ia = a.inputs[k];
      if (!ia.defined() || ia.impl() == one.input.impl() || prod_one.count(ia.impl())) continue;
      GRASP_CHECK(b.inputs[k].defined() && ia.shape() == b.inputs[k].shape(), "export --dynamic-batch: op #", i, " (",
                  a.op, ") reads a constant of shape ", ia.shape(), " at batch 1 and ",
                  b.inputs[k].defined() ? b.inputs[k].shape() : Shape{}, " at batch 2; export with a fixed batch");
    }
  }
}

class GraphBuilder {
 public:
  GraphBuilder(onnx::GraphProto& g, const Module& model, bool dynamic_batch) : g_(g), dynamic_(dynamic_batch) {
    for (const auto& [name, t] : model.named_parameters()) weight_names_[t.impl()] = name;
    for (const auto& [name, t] : model.named_buffers()) weight_names_[t.impl()] = name;
  }

  void name_value(const Tensor& t, const std::string& name) { names_[t.impl()] = name; }

  // The name of an op operand: a value computed earlier, the input, or a constant (an initializer
  // named by its state-dict key when it is a parameter or buffer).
  std::string operand(const Tensor& t) {
    auto it = names_.find(t.impl());
    if (it != names_.end()) return it->second;
    auto w = weight_names_.find(t.impl());
    const std::string name = w != weight_names_.end() ? w->second : "const_" + std::to_string(constants_++);
    add_float_initializer(name, t.shape(), t.data());
    names_[t.impl()] = name;
    return name;
  }

  std::string output_name(const Tensor& t, const std::string& fallback) {
    auto it = names_.find(t.impl());
    if (it != names_.end()) return it->second;
    names_[t.impl()] = fallback;
    return fallback;
  }

  void add_float_initializer(const std::string& name, const Shape& shape, const float* data) {
    TensorProto* p = g_.add_initializer();
    p->set_name(name);
    p->set_data_type(TensorProto::FLOAT);
    for (int64_t d : shape) p->add_dims(d);
    p->set_raw_data(data, sizeof(float) * static_cast<size_t>(ag::numel_of(shape)));
    values_ += ag::numel_of(shape);
  }

  std::string int_initializer(const std::vector<int64_t>& values) {
    const std::string name = "const_" + std::to_string(constants_++);
    TensorProto* p = g_.add_initializer();
    p->set_name(name);
    p->set_data_type(TensorProto::INT64);
    p->add_dims(static_cast<int64_t>(values.size()));
    p->set_raw_data(values.data(), sizeof(int64_t) * values.size());
    values_ += static_cast<int64_t>(values.size());
    return name;
  }

  std::string float_scalar(float v) {
    const std::string name = "const_" + std::to_string(constants_++);
    add_float_initializer(name, {}, &v);
    return name;
  }

  NodeProto& node(const std::string& type, const std::vector<std::string>& inputs, const std::string& output) {
    NodeProto* n = g_.add_node();
    n->set_op_type(type);
    n->set_name(type + "_" + std::to_string(g_.node_size()));
    for (const auto& in : inputs) n->add_input(in);
    n->add_output(output);
    ++op_types_[type];
    return *n;
  }

  std::string temp() { return "tmp_" + std::to_string(temps_++); }

  // Appends the ONNX form of one traced op; its result gets the name `out`.
  void convert(const TracedOp& op, const std::string& out) {
    auto in = [&](size_t k) { return operand(op.inputs.at(k)); };
    const std::string& t = op.op;
    static const std::unordered_map<std::string, std::string> simple = {
        {"add", "Add"},   {"sub", "Sub"},         {"mul", "Mul"},   {"div", "Div"},   {"relu", "Relu"},
        {"sigmoid", "Sigmoid"}, {"tanh", "Tanh"}, {"exp", "Exp"},   {"log", "Log"},   {"sqrt", "Sqrt"},
        {"neg", "Neg"},   {"matmul", "MatMul"},   {"detach", "Identity"}, {"clone", "Identity"}};
    if (auto s = simple.find(t); s != simple.end()) {
      std::vector<std::string> ins;
      for (size_t k = 0; k < op.inputs.size(); ++k) ins.push_back(in(k));
      node(s->second, ins, out);
    } else if (t == "conv2d" || t == "dropout_conv2d") {
      GRASP_CHECK(op.attr_int("dropout") == 0, "export: ", t, " with training-mode dropout has no ONNX form");
      const Shape& w = op.inputs[1].shape();
      std::vector<std::string> ins = {in(0), in(1)};
      if (op.inputs[2].defined()) ins.push_back(in(2));
      NodeProto& n = node("Conv", ins, out);
      ints(n, "kernel_shape", {w[2], w[3]});
      const int64_t s = op.attr_int("stride"), p = op.attr_int("padding");
      ints(n, "strides", {s, s});
      ints(n, "pads", {p, p, p, p});
    } else if (t == "conv_transpose2d") {
      const Shape& w = op.inputs[1].shape();
      std::vector<std::string> ins = {in(0), in(1)};
      if (op.inputs[2].defined()) ins.push_back(in(2));
      NodeProto& n = node("ConvTranspose", ins, out);
      ints(n, "kernel_shape", {w[2], w[3]});
      const int64_t s = op.attr_int("stride"), p = op.attr_int("padding"), q = op.attr_int("output_padding");
      ints(n, "strides", {s, s});
      ints(n, "pads", {p, p, p, p});
      if (q != 0) ints(n, "output_padding", {q, q});
    } else if (t == "batch_norm2d") {
      GRASP_CHECK(op.attr_int("training") == 0, "export: batch_norm2d in training mode has no ONNX form");
      const bool relu = op.attr_int("relu") != 0;  // BN + ReLU fused in one op: two ONNX nodes
      const std::string bn_out = relu ? temp() : out;
      NodeProto& n = node("BatchNormalization", {in(0), in(1), in(2), in(3), in(4)}, bn_out);
      real(n, "epsilon", op.attr_real("eps"));
      real(n, "momentum", 1.0 - op.attr_real("momentum"));  // ONNX's momentum weighs the old statistics
      if (relu) node("Relu", {bn_out}, out);
    } else if (t == "pow") {
      node("Pow", {in(0), float_scalar(static_cast<float>(op.attr_real("exponent")))}, out);
    } else if (t == "max_pool2d") {
      NodeProto& n = node("MaxPool", {in(0)}, out);
      const int64_t k = op.attr_int("kernel"), s = op.attr_int("stride"), p = op.attr_int("padding");
      ints(n, "kernel_shape", {k, k});
      ints(n, "strides", {s, s});
      ints(n, "pads", {p, p, p, p});
    } else if (t == "concat") {
      std::vector<std::string> ins;
      for (size_t k = 0; k < op.inputs.size(); ++k) ins.push_back(in(k));
      integer(node("Concat", ins, out), "axis", op.attr_int("axis"));
    } else if (t == "slice") {
      node("Slice",
           {in(0), int_initializer({op.attr_int("start")}), int_initializer({op.attr_int("end")}),
            int_initializer({op.attr_int("axis")})},
           out);
    } else if (t == "permute") {
      ints(node("Transpose", {in(0)}, out), "perm", op.attr_ints("order"));
    } else if (t == "reshape") {
      std::vector<int64_t> shape = op.attr_ints("shape");
      if (dynamic_ && !shape.empty()) shape[0] = -1;  // checked: dim 0 scales with the batch
      node("Reshape", {in(0), int_initializer(shape)}, out);
    } else if (t == "sum" || t == "mean") {
      const std::vector<int64_t>& axes = op.attr_ints("axes");
      if (t == "sum") {
        integer(node("ReduceSum", {in(0), int_initializer(axes)}, out), "keepdims", op.attr_int("keepdim"));
      } else {
        NodeProto& n = node("ReduceMean", {in(0)}, out);
        ints(n, "axes", axes);
        integer(n, "keepdims", op.attr_int("keepdim"));
      }
    } else if (t == "quantize_rows") {
      convert_quantize_rows(op, out);
    } else {
      GRASP_FAIL("export: the traced op '", t, "' has no ONNX form");
    }
  }

  int64_t values() const { return values_; }
  const std::map<std::string, int>& op_types() const { return op_types_; }

 private:
  // q = codebook[argmin_j (|e_j|^2 - 2 z·e_j)]: the nearest row as ag::nearest_codes computes it.
  // (OpenCV DNN 4.6 imports Gather only with constant indices, so it cannot run this part; ONNX
  // Runtime can. A one-hot product instead needs a two-sided broadcast OpenCV 4.6 lacks too.)
  void convert_quantize_rows(const TracedOp& op, const std::string& out) {
    const Tensor& z = op.inputs.at(0);
    const Tensor& e = op.inputs.at(1);  // [K, D]
    const int64_t k = e.size(0), d = e.size(1);
    std::vector<float> e2(k), et(static_cast<size_t>(k * d));
    for (int64_t j = 0; j < k; ++j) {
      float s = 0.f;
      for (int64_t c = 0; c < d; ++c) {
        const float v = e.data()[j * d + c];
        s += v * v;
        et[c * k + j] = v;
      }
      e2[j] = s;
    }
    const std::string base = operand(e);
    const std::string e2_name = base + ".squared_norms", et_name = base + ".transposed";
    add_float_initializer(e2_name, {k}, e2.data());
    add_float_initializer(et_name, {d, k}, et.data());
    const std::string dots = temp(), scaled = temp(), dist = temp(), idx = temp();
    node("MatMul", {operand(z), et_name}, dots);           // [M, K]
    node("Mul", {dots, float_scalar(-2.f)}, scaled);       // exact: a power of two
    node("Add", {e2_name, scaled}, dist);                  // [M, K]
    NodeProto& am = node("ArgMin", {dist}, idx);           // [M], the first minimum as nearest_codes
    integer(am, "axis", 1);
    integer(am, "keepdims", 0);
    integer(node("Gather", {base, idx}, out), "axis", 0);  // [M, D]
  }

  static void ints(NodeProto& n, const char* name, const std::vector<int64_t>& v) {
    AttributeProto* a = n.add_attribute();
    a->set_name(name);
    a->set_type(AttributeProto::INTS);
    for (int64_t x : v) a->add_ints(x);
  }
  static void integer(NodeProto& n, const char* name, int64_t v) {
    AttributeProto* a = n.add_attribute();
    a->set_name(name);
    a->set_type(AttributeProto::INT);
    a->set_i(v);
  }
  static void real(NodeProto& n, const char* name, double v) {
    AttributeProto* a = n.add_attribute();
    a->set_name(name);
    a->set_type(AttributeProto::FLOAT);
    a->set_f(static_cast<float>(v));
  }

  onnx::GraphProto& g_;
  bool dynamic_;
  std::unordered_map<const ag::TensorImpl*, std::string> names_, weight_names_;
  std::map<std::string, int> op_types_;
  int constants_ = 0, temps_ = 0;
  int64_t values_ = 0;
};

void set_value_info(onnx::ValueInfoProto& v, const std::string& name, const Shape& shape, bool dynamic_batch) {
  v.set_name(name);
  auto* tt = v.mutable_type()->mutable_tensor_type();
  tt->set_elem_type(TensorProto::FLOAT);
  auto* sh = tt->mutable_shape();
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i == 0 && dynamic_batch) sh->add_dim()->set_dim_param("N");
    else sh->add_dim()->set_dim_value(shape[i]);
  }
}

}  // namespace

OnnxExportSummary export_onnx(GraspModel& model, const OnnxExportOptions& o) {
  GRASP_CHECK(o.opset >= 13 && o.opset <= 17, "export --opset: expected 13..17, got ", o.opset);
  GRASP_CHECK(o.height > 0 && o.width > 0, "export: expected a positive input size, got ", o.height, "x", o.width);
  const Traced traced = trace_forward(model, 1, o);
  const auto producer = producers(traced);
  const std::vector<size_t> order = needed_ops(traced, producer);
  if (o.dynamic_batch) check_batch_scaling(traced, trace_forward(model, 2, o), order);

  onnx::ModelProto m;
  m.set_ir_version(o.opset >= 15 ? 8 : 7);
  m.set_producer_name("ginnet.cpp");
  m.set_producer_version(GRASP_VERSION);
  m.set_doc_string(o.doc);
  onnx::OperatorSetIdProto* opset = m.add_opset_import();
  opset->set_domain("");
  opset->set_version(o.opset);
  auto meta = [&](const std::string& k, const std::string& v) {
    onnx::StringStringEntryProto* e = m.add_metadata_props();
    e->set_key(k);
    e->set_value(v);
  };
  meta("arch", model.config.arch);
  meta("input_channels", std::to_string(model.config.input_channels));
  meta("channel_size", std::to_string(model.config.channel_size));
  meta("input", model.config.input_channels == 4   ? "depth, R, G, B"
                : model.config.input_channels == 3 ? "R, G, B"
                                                   : "depth");

  onnx::GraphProto& g = *m.mutable_graph();
  g.set_name(model.config.arch);
  GraphBuilder b(g, model, o.dynamic_batch);
  b.name_value(traced.input, "x");
  set_value_info(*g.add_input(), "x", traced.input.shape(), o.dynamic_batch);
  // The outputs keep their names even when an op produces one of them in the middle of the graph.
  for (int i = 0; i < 4; ++i) {
    const Tensor& out = traced.outputs[i];
    GRASP_CHECK(out.impl() != traced.input.impl() && producer.count(out.impl()), "export: output ", kOutputNames[i],
                " is not computed by a traced op");
    b.name_value(out, kOutputNames[i]);
  }
  for (size_t i : order) {
    const TracedOp& op = traced.ops[i];
    b.convert(op, b.output_name(op.output, op.op + "_" + std::to_string(i)));
  }
  for (int i = 0; i < 4; ++i) set_value_info(*g.add_output(), kOutputNames[i], traced.outputs[i].shape(), o.dynamic_batch);

  try {
    onnx::checker::check_model(m);
  } catch (const std::exception& e) {
    GRASP_FAIL("export: the ONNX checker refused the graph: ", e.what());
  }
  OnnxExportSummary s;
  s.nodes = g.node_size();
  s.initializers = g.initializer_size();
  s.initializer_values = b.values();
  s.op_types = b.op_types();
  GRASP_CHECK(m.SerializeToString(&s.bytes), "export: could not serialise the ONNX model");
  return s;
}

OnnxExportSummary export_onnx(GraspModel& model, const std::filesystem::path& path, const OnnxExportOptions& o) {
  OnnxExportSummary s = export_onnx(model, o);
  write_file_atomic(path, s.bytes.data(), s.bytes.size());
  return s;
}

}  // namespace grasp::interop
