// Tests of the inert pickle machine and the PyTorch containers: opcodes, malicious pickles, strided
// storages, module walks, and one-line errors for bad input (all bytes built here).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "common/check.h"
#include "torch/pickle.h"
#include "torch/torch_file.h"
#include "torch/torch_state.h"
#include "torch/torch_bytes.h"
#include "support/error_of.h"
#include "support/scratch.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;
using grasp::pickle::Kind;
using grasp::pickle::Pickle;
using grasp::pickle::Ref;
using grasp::testing::error_of;
using grasp::testing::ModuleSpec;
using grasp::testing::PickleBytes;
using grasp::testing::TensorSpec;

Pickle parse(const std::string& s) {
  return pickle::parse(reinterpret_cast<const uint8_t*>(s.data()), s.size(), "test.pkl");
}
std::string parse_error(const std::string& s) { return error_of([&] { parse(s); }); }

// The state dict of a pickle whose storages are given as raw bytes by key.
TorchStateDict state_of(const std::string& pkl, const std::map<std::string, std::string>& data) {
  const Pickle p = parse(pkl);
  const auto storages = torch_storages(p);
  return torch_state_dict(p, storages, [&](const TorchStorage& s) {
    return reinterpret_cast<const uint8_t*>(data.at(s.key).data());
  }, 1 << 20);
}
std::string state_error(const std::string& pkl, const std::map<std::string, std::string>& data = {}) {
  return error_of([&] { state_of(pkl, data); });
}

std::vector<float> floats(const StoredTensor& t) { return t.to_f32(); }

bool one_line(const std::string& s) { return !s.empty() && s.find('\n') == std::string::npos; }

TensorSpec f32(const std::string& key, int64_t numel, std::vector<int64_t> size, std::vector<int64_t> stride,
               int64_t offset = 0) {
  TensorSpec t;
  t.key = key;
  t.numel = numel;
  t.size = std::move(size);
  t.stride = std::move(stride);
  t.offset = offset;
  return t;
}

}  // namespace

TEST(TorchPickle, ReadsTheOpcodesOfProtocols2To5) {
  PickleBytes b;
  b.proto(4).op(0x95).le(0, 8);  // FRAME (length not enforced beyond the input)
  b.op(']').op(0x94);            // EMPTY_LIST, MEMOIZE -> memo 0
  b.mark();
  b.op('K').le(200, 1).op('M').le(60000, 2).op('J').le(static_cast<uint32_t>(-5), 4);
  b.op(0x8a).op(2).le(0xff00, 2);  // LONG1 -256
  b.op(0x8a).op(10).raw(std::string("\x01\0\0\0\0\0\0\0\0\x01", 10));  // LONG1 wider than int64
  b.op('G').raw(std::string("\x40\x09\x21\xfb\x54\x44\x2d\x18", 8));  // BINFLOAT pi, big-endian
  b.op(0x88).op(0x89).op('N');
  b.op(0x8c).op(3).raw("abc").op('U').op(2).raw("hi").op('T').le(1, 4).raw("x");
  b.op('C').op(2).raw(std::string("\x00\xff", 2)).op('B').le(1, 4).raw("b").op(0x8e).le(1, 8).raw("8");
  b.op(0x8d).le(2, 8).raw("u8");
  b.op(')').op('K').le(1, 1).op(0x85).op('K').le(1, 1).op('K').le(2, 1).op(0x86);
  b.op('K').le(1, 1).op('K').le(2, 1).op('K').le(3, 1).op(0x87);
  b.op(0x8f).mark().op('K').le(7, 1).op(0x90);                           // EMPTY_SET, ADDITEMS
  b.mark().op('K').le(8, 1).op(0x91);                                    // FROZENSET
  b.op('}').op('r').le(70000, 4).mark().str("k").op('K').le(9, 1).op('u');  // EMPTY_DICT, LONG_BINPUT, SETITEMS
  b.op('j').le(70000, 4).str("k2").op('K').le(10, 1).op('s').op('0');      // LONG_BINGET, SETITEM, POP
  b.op(0x8c).op(11).raw("collections").op(0x8c).op(11).raw("OrderedDict").op(0x93).op(')').op('R');  // STACK_GLOBAL, REDUCE
  b.global("__builtin__", "set").mark().op(']').mark().str("a").op('e').tuple().op('R');             // set(['a'])
  b.global("mymod", "Thing").op(')').op(0x81).op('}').str("w").op('K').le(4, 1).op('s').op('b');     // NEWOBJ, BUILD
  b.mark().op('K').le(1, 1).op('1');                                   // POP_MARK
  b.op('2').op('0');                                                   // DUP, POP
  b.mark().str("tail").op('l').op('0');                                // LIST
  b.mark().str("dk").op('K').le(0, 1).op('d').op('0');                 // DICT
  b.op('e');                                                           // APPENDS into memo 0's list
  b.op('h').le(0, 1).stop();                                           // BINGET 0: the list itself
  const Pickle p = parse(b.s);
  EXPECT_EQ(p.protocol, 4);
  EXPECT_EQ(p.end, b.s.size());
  const auto& list = p.at(p.root);
  ASSERT_EQ(list.kind, Kind::List);
  const auto& it = list.items;
  ASSERT_EQ(it.size(), 26u) << pickle::repr(p, p.root, 1);
  auto kind = [&](size_t i) { return p.at(it[i]).kind; };
  auto integer = [&](size_t i) { return p.at(it[i]).integer; };
  auto text = [&](size_t i) { return p.at(it[i]).text; };
  EXPECT_EQ(integer(0), 200);
  EXPECT_EQ(integer(1), 60000);
  EXPECT_EQ(integer(2), -5);
  EXPECT_EQ(integer(3), -256);
  EXPECT_EQ(kind(4), Kind::BigInt);
  EXPECT_EQ(text(4).size(), 10u);
  EXPECT_DOUBLE_EQ(p.at(it[5]).real, M_PI);
  EXPECT_EQ(kind(6), Kind::Bool);
  EXPECT_EQ(integer(6), 1);
  EXPECT_EQ(integer(7), 0);
  EXPECT_EQ(kind(8), Kind::None);
  EXPECT_EQ(text(9), "abc");
  EXPECT_EQ(text(10), "hi");
  EXPECT_EQ(text(11), "x");
  EXPECT_EQ(kind(12), Kind::Bytes);
  EXPECT_EQ(text(12), std::string("\x00\xff", 2));
  EXPECT_EQ(text(13), "b");
  EXPECT_EQ(text(14), "8");
  EXPECT_EQ(text(15), "u8");
  EXPECT_EQ(p.at(it[16]).items.size(), 0u);
  EXPECT_EQ(p.at(it[17]).items.size(), 1u);
  EXPECT_EQ(p.at(it[18]).items.size(), 2u);
  EXPECT_EQ(p.at(it[19]).items.size(), 3u);
  EXPECT_EQ(kind(20), Kind::Set);
  EXPECT_EQ(kind(21), Kind::Set);
  ASSERT_EQ(kind(22), Kind::Dict);
  EXPECT_EQ(p.at(p.dict_get(it[22], "k")).integer, 9);
  EXPECT_EQ(p.at(p.dict_get(it[22], "k2")).integer, 10);
  EXPECT_EQ(kind(23), Kind::Dict);  // OrderedDict() built by this code
  ASSERT_EQ(kind(24), Kind::Set);   // set(['a'])
  EXPECT_TRUE(p.is_str(p.at(it[24]).items.at(0), "a"));
  ASSERT_EQ(kind(25), Kind::Object);  // mymod.Thing, never constructed, its state recorded
  EXPECT_EQ(p.at(p.at(it[25]).callable).text, "mymod.Thing");
  EXPECT_EQ(p.at(p.dict_get(p.at(it[25]).state, "w")).integer, 4);
}

TEST(TorchPickle, NewobjAndBuildMakeInertObjectsWithTheirState) {
  PickleBytes b;
  b.proto(2).global("inference.models.GINNet", "GenerativeInceptionNN").op(')').op(0x81).op('}').str("x").op('K').le(3, 1);
  b.op('s').op('b').stop();
  const Pickle p = parse(b.s);
  const auto& o = p.at(p.root);
  ASSERT_EQ(o.kind, Kind::Object);
  EXPECT_EQ(p.at(o.callable).text, "inference.models.GINNet.GenerativeInceptionNN");
  EXPECT_EQ(p.at(p.dict_get(o.state, "x")).integer, 3);
}

// A __reduce__ of os.system, as Python's pickle writes it (protocol 2 and 4): recorded, never run;
// wherever a tensor should be, it is refused by name; elsewhere in a module it is ignored.
TEST(TorchPickle, MaliciousReduceIsRecordedNeverRun) {
  grasp::testing::Scratch s("torch_evil");
  const fs::path victim = s.dir / "PWNED";
  const std::string cmd = "touch " + victim.string();
  // pickle.dumps(Evil(), protocol=2) with Evil.__reduce__ = (os.system, (cmd,)):
  const std::string p2 = PickleBytes().proto(2).global("posix", "system").op('q').op(0).str(cmd).op('q').op(1)
                             .op(0x85).op('q').op(2).reduce().op('q').op(3).stop().s;
  // protocol 4: FRAME, SHORT_BINUNICODE, MEMOIZE, STACK_GLOBAL
  PickleBytes q;
  q.proto(4).op(0x95).le(0, 8).op(0x8c).op(5).raw("posix").op(0x94).op(0x8c).op(6).raw("system").op(0x94).op(0x93).op(0x94);
  q.op(0x8c).op(static_cast<uint8_t>(cmd.size())).raw(cmd).op(0x94).op(0x85).op(0x94).reduce().op(0x94).stop();
  for (const std::string& bytes : {p2, q.s}) {
    const Pickle p = parse(bytes);
    const auto& call = p.at(p.root);
    ASSERT_EQ(call.kind, Kind::Call);
    EXPECT_EQ(p.at(call.callable).text, "posix.system");
    EXPECT_TRUE(p.is_str(p.at(call.args).items.at(0), cmd));
    EXPECT_EQ(pickle::repr(p, p.root).rfind("posix.system('touch ", 0), 0u) << pickle::repr(p, p.root);
    const std::string e = state_error(bytes);
    EXPECT_NE(e.find("posix.system"), std::string::npos) << e;
    EXPECT_FALSE(fs::exists(victim));
  }
  // As a state-dict entry: refused, naming the global.
  PickleBytes sd;
  sd.proto(2).ordered_dict().mark().str("conv1.weight").global("os", "system").mark().str(cmd).tuple().reduce().op('u').stop();
  std::string e = state_error(sd.s);
  EXPECT_NE(e.find("'conv1.weight' is a call of os.system, not a tensor"), std::string::npos) << e;
  EXPECT_TRUE(one_line(e)) << e;
  // As a module attribute that holds no tensor: ignored, the tensors load, nothing ran.
  ModuleSpec m;
  m.parameters = {{"weight", f32("0", 2, {2}, {1})}};
  PickleBytes mod;
  mod.proto(2).module(m);
  mod.s.pop_back();  // reopen the module's dict before BUILD: add an attribute "hook" = os.system(cmd)
  mod.str("hook").global("os", "system").mark().str(cmd).tuple().reduce().op('s').op('b').stop();
  const TorchStateDict st = state_of(mod.s, {{"0", grasp::testing::f32_bytes({1, 2})}});
  EXPECT_EQ(floats(st.tensors.at("weight")), (std::vector<float>{1, 2}));
  // As a storage type: refused by name.
  PickleBytes ty;
  ty.proto(2).ordered_dict().mark().str("w").global("torch._utils", "_rebuild_tensor_v2").mark().mark().str("storage");
  ty.global("posix", "system").str("0").str("cpu").integer(1).tuple().op('Q').integer(0).ints({1}).ints({1});
  ty.boolean(false).ordered_dict().tuple().reduce().op('u').stop();
  e = state_error(ty.s, {{"0", grasp::testing::f32_bytes({1})}});
  EXPECT_NE(e.find("storage type posix.system is outside the allowlist"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(victim));
}

TEST(TorchPickle, UnknownAndUnsupportedOpcodesAreNamedWithTheirOffset) {
  EXPECT_NE(parse_error("\x80\x02N\xff.").find("unknown pickle opcode 0xff at byte 3"), std::string::npos)
      << parse_error("\x80\x02N\xff.");
  std::string e = parse_error("\x80\x02(cos\nsystem\ni");
  EXPECT_NE(e.find("opcode INST at byte"), std::string::npos) << e;
  EXPECT_NE(e.find("not supported"), std::string::npos) << e;
  e = parse_error("\x80\x02\x82\x01.");
  EXPECT_NE(e.find("opcode EXT1 at byte 2: not supported"), std::string::npos) << e;
  e = parse_error("\x80\x06N.");
  EXPECT_NE(e.find("protocol 6 is newer than 5"), std::string::npos) << e;
  EXPECT_TRUE(one_line(e));
}

TEST(TorchPickle, TruncatedPicklesAreRefusedAtEveryCut) {
  TensorSpec t = f32("0", 4, {2, 2}, {2, 1});
  t.parameter = true;
  const std::string whole = PickleBytes().proto(2).state_dict({{"a.weight", t}}).stop().s;
  ASSERT_NO_THROW(parse(whole));
  for (size_t cut = 0; cut < whole.size(); ++cut) {
    const std::string e = parse_error(whole.substr(0, cut));
    EXPECT_FALSE(e.empty()) << "cut " << cut;
    EXPECT_TRUE(one_line(e)) << e;
  }
  EXPECT_NE(parse_error("\x80\x02N").find("truncated pickle: it ends at byte 3 without STOP"), std::string::npos);
}

TEST(TorchPickle, LengthsMemoAndStackMisuseAreRefusedBeforeAllocating) {
  // Lengths far beyond the input: refused from the length field, nothing allocated.
  std::string e = parse_error(PickleBytes().proto(2).op('X').le(0xFFFFFFFFu, 4).raw("ab").s);
  EXPECT_NE(e.find("BINUNICODE at byte 2: truncated: needs 4294967295 bytes, 2 left"), std::string::npos) << e;
  e = parse_error(PickleBytes().proto(4).op(0x8e).le(uint64_t{1} << 62, 8).s);
  EXPECT_NE(e.find("BINBYTES8 at byte 2: truncated"), std::string::npos) << e;
  e = parse_error(PickleBytes().proto(4).op(0x95).le(uint64_t{1} << 40, 8).stop().s);
  EXPECT_NE(e.find("FRAME"), std::string::npos) << e;
  e = parse_error(PickleBytes().proto(2).op(0x8b).le(0x7FFFFFFF, 4).s);
  EXPECT_NE(e.find("LONG4 at byte 2: truncated"), std::string::npos) << e;
  // The memo.
  e = parse_error("\x80\x02h\x05.");
  EXPECT_NE(e.find("BINGET at byte 2: memo index 5 was never stored"), std::string::npos) << e;
  e = parse_error("\x80\x02j\xff\xff\xff\xff.");
  EXPECT_NE(e.find("memo index 4294967295 was never stored"), std::string::npos) << e;
  e = parse_error(std::string("\x80\x02q\x00.", 5));
  EXPECT_NE(e.find("BINPUT at byte 2: the stack is empty"), std::string::npos) << e;
  // The stack and the marks.
  EXPECT_NE(parse_error("\x80\x02R.").find("REDUCE at byte 2: the stack is empty"), std::string::npos);
  EXPECT_NE(parse_error("\x80\x02]Ne.").find("APPENDS at byte 4: no MARK before it"), std::string::npos);
  EXPECT_NE(parse_error("\x80\x02}(Nu.").find("SETITEMS at byte 5: expected key-value pairs, got 1 items"),
            std::string::npos);
  EXPECT_NE(parse_error("\x80\x02NN(0.").find("POP at byte 5: the stack is empty (above the last MARK)"),
            std::string::npos);
  EXPECT_NE(parse_error("\x80\x02NNR.").find("REDUCE at byte 4: expected a tuple of arguments, got a none"),
            std::string::npos);
  EXPECT_NE(parse_error("\x80\x02NNa.").find("APPEND at byte 4: expected a list to add to, got a none"),
            std::string::npos)
      << parse_error("\x80\x02NNa.");
}

// Strings must be UTF-8, as Python requires (and a tensor name must be writable as JSON).
TEST(TorchPickle, StringsAndGlobalNamesMustBeUtf8) {
  std::string e = parse_error(std::string("\x80\x02X\x02\x00\x00\x00\xc3\x28.", 10));
  EXPECT_NE(e.find("BINUNICODE at byte 2: the string is not valid UTF-8"), std::string::npos) << e;
  e = parse_error("\x80\x02" "cos\nsys\xff" "tem\n.");
  EXPECT_NE(e.find("GLOBAL at byte 2: the global's name is not valid UTF-8"), std::string::npos) << e;
  EXPECT_TRUE(pickle::is_utf8("conv1.weight \xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80"));
  for (const char* bad : {"\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80", "\xe2\x82", "\xff"})
    EXPECT_FALSE(pickle::is_utf8(bad)) << bad;
}

// Nesting costs no recursion (values refer to each other by index): 200k nested tuples and a
// list that contains itself parse, print bounded; a module that contains itself, and modules shared
// into exponentially many paths, are refused.
TEST(TorchPickle, DeepNestingAndCyclesAreBounded) {
  std::string deep = "\x80\x02N";
  deep += std::string(200'000, '\x85');
  deep += ".";
  const Pickle p = parse(deep);
  EXPECT_LT(pickle::repr(p, p.root).size(), 500u);
  const Pickle cyc = parse(std::string("\x80\x02]q\x00h\x00\x61.", 9));  // l = []; l.append(l)
  EXPECT_EQ(cyc.at(cyc.root).items.at(0), cyc.root);
  EXPECT_EQ(pickle::repr(cyc, cyc.root), "[[[[...]]]]");
  // A module whose _modules holds itself (through the memo).
  PickleBytes m;
  m.proto(2).global("torch.nn.modules.container", "Sequential").op(')').op(0x81).op('q').op(0).op('}').mark();
  m.str("_parameters").ordered_dict().str("_modules").ordered_dict().mark().str("self").op('h').op(0).op('u');
  m.op('u').op('b').stop();
  std::string e = state_error(m.s);
  EXPECT_NE(e.find("modules nest deeper than 64 levels"), std::string::npos) << e;
  EXPECT_TRUE(one_line(e));
  // 40 levels, each holding the level below twice (through the memo): 2^40 visits from 2 kB, refused.
  PickleBytes dag;
  dag.proto(2);
  for (int i = 0; i <= 40; ++i) {
    dag.global("torch.nn.modules.container", "Sequential").op(')').op(0x81).op('q').op(static_cast<uint8_t>(i));
    dag.op('}').mark().str("_parameters").ordered_dict().str("_modules").ordered_dict().mark();
    if (i > 0) dag.str("a").op('h').op(static_cast<uint8_t>(i - 1)).str("b").op('h').op(static_cast<uint8_t>(i - 1));
    dag.op('u').op('u').op('b').op('0');
  }
  dag.op('h').op(40).stop();
  e = state_error(dag.s);
  EXPECT_NE(e.find("submodules shared over and over; refused"), std::string::npos) << e;
}

TEST(TorchState, ModuleNamesAsStateDictMakesThem) {
  ModuleSpec conv;
  conv.parameters = {{"weight", f32("w", 2, {2}, {1})}, {"bias", std::nullopt}};
  conv.parameters[0].second->parameter = true;
  ModuleSpec bn;
  bn.module = "torch.nn.modules.batchnorm";
  bn.cls = "BatchNorm2d";
  TensorSpec tracked = f32("n", 1, {}, {});
  tracked.type = "LongStorage";
  bn.buffers = {{"running_mean", f32("m", 2, {2}, {1})}, {"num_batches_tracked", tracked}, {"scratch", f32("m", 2, {2}, {1})}};
  bn.non_persistent = {"scratch"};
  ModuleSpec block;
  block.module = "inference.models.grasp_model";
  block.cls = "InceptionBlock";
  block.children = {{"conv_cat2", conv}, {"gone", std::nullopt}};
  ModuleSpec net;
  net.module = "inference.models.GINNet";
  net.cls = "GenerativeInceptionNN";
  net.children = {{"inception1", block}, {"bn1", bn}};
  const std::map<std::string, std::string> data = {
      {"w", grasp::testing::f32_bytes({1, 2})},
      {"m", grasp::testing::f32_bytes({3, 4})},
      {"n", std::string("\x07\0\0\0\0\0\0\0", 8)}};
  const TorchStateDict st = state_of(PickleBytes().proto(2).module(net).stop().s, data);
  EXPECT_EQ(st.root, "inference.models.GINNet.GenerativeInceptionNN");
  std::vector<std::string> names;
  for (const auto& [n, t] : st.tensors) names.push_back(n);
  EXPECT_EQ(names, (std::vector<std::string>{"bn1.num_batches_tracked", "bn1.running_mean", "inception1.conv_cat2.weight"}));
  EXPECT_EQ(st.parameters, (std::set<std::string>{"inception1.conv_cat2.weight"}));
  const StoredTensor& n = st.tensors.at("bn1.num_batches_tracked");
  EXPECT_EQ(n.dtype, "I64");
  EXPECT_TRUE(n.shape.empty());
  EXPECT_EQ(n.to_f64(), (std::vector<double>{7}));

  // The same tensors as a plain state dict, and wrapped as {'state_dict': ...} / {'model': module}.
  const std::string sd = PickleBytes().state_dict({{"conv1.weight", f32("w", 2, {2}, {1})}}).s;
  for (const std::string& pkl :
       {PickleBytes().proto(2).raw(sd).stop().s,
        PickleBytes().proto(2).op('}').mark().str("epoch").integer(3).str("state_dict").raw(sd).op('u').stop().s}) {
    const TorchStateDict s = state_of(pkl, data);
    EXPECT_EQ(s.root, "state dict");
    ASSERT_EQ(s.tensors.size(), 1u);
    EXPECT_EQ(floats(s.tensors.at("conv1.weight")), (std::vector<float>{1, 2}));
  }
  const TorchStateDict wrapped =
      state_of(PickleBytes().proto(2).op('}').str("model").module(net).op('s').stop().s, data);
  EXPECT_EQ(wrapped.tensors.size(), 3u);
}

// Tensors sharing one storage at offsets, a transposed (non-contiguous) view copied in row-major
// order, an expanded view refused, a tensor beyond its storage refused.
TEST(TorchState, SharedStoragesOffsetsAndStrides) {
  std::vector<float> six = {0, 1, 2, 3, 4, 5};
  const std::map<std::string, std::string> data = {{"s", grasp::testing::f32_bytes(six)}};
  const std::string pkl = PickleBytes().proto(2).state_dict({
      {"first", f32("s", 6, {2}, {1}, 0)},
      {"last", f32("s", 6, {3}, {1}, 3)},
      {"matrix", f32("s", 6, {2, 3}, {3, 1})},
      {"transposed", f32("s", 6, {3, 2}, {1, 3})},
      {"every_other", f32("s", 6, {3}, {2}, 1)},
      {"empty", f32("s", 6, {0, 4}, {4, 1})},
      {"scalar", f32("s", 6, {}, {}, 5)},
  }).stop().s;
  const TorchStateDict st = state_of(pkl, data);
  EXPECT_EQ(floats(st.tensors.at("first")), (std::vector<float>{0, 1}));
  EXPECT_EQ(floats(st.tensors.at("last")), (std::vector<float>{3, 4, 5}));
  EXPECT_EQ(floats(st.tensors.at("matrix")), six);
  EXPECT_EQ(floats(st.tensors.at("transposed")), (std::vector<float>{0, 3, 1, 4, 2, 5}));
  EXPECT_EQ(st.tensors.at("transposed").shape, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(floats(st.tensors.at("every_other")), (std::vector<float>{1, 3, 5}));
  EXPECT_TRUE(st.tensors.at("empty").bytes.empty());
  EXPECT_EQ(floats(st.tensors.at("scalar")), (std::vector<float>{5}));

  std::string e = state_error(PickleBytes().proto(2).state_dict({{"w", f32("s", 6, {3}, {1}, 4)}}).stop().s, data);
  EXPECT_NE(e.find("'w' of size [3] and stride [1] at offset 4 needs 7 elements of storage 's', which has 6 (storage "
                   "shorter than the tensor)"),
            std::string::npos)
      << e;
  e = state_error(PickleBytes().proto(2).state_dict({{"x", f32("s", 6, {100, 6}, {0, 1})}}).stop().s, data);
  EXPECT_NE(e.find("an expanded view"), std::string::npos) << e;
  e = state_error(PickleBytes().proto(2).state_dict({{"x", f32("s", 6, {2, 3}, {3})}}).stop().s, data);
  EXPECT_NE(e.find("has size [2, 3] but stride [3]"), std::string::npos) << e;
  // The largest index, not the element count, is what must fit: a [2, 2] view with stride [4, 1] needs 6.
  EXPECT_NO_THROW(state_of(PickleBytes().proto(2).state_dict({{"x", f32("s", 6, {2, 2}, {4, 1})}}).stop().s, data));
  e = state_error(PickleBytes().proto(2).state_dict({{"x", f32("s", 6, {2, 2}, {5, 1})}}).stop().s, data);
  EXPECT_NE(e.find("needs 7 elements"), std::string::npos) << e;
}

TEST(TorchState, WhatIsNotATensorIsNamed) {
  std::string e = state_error(PickleBytes().proto(2).global("torch._utils", "_rebuild_qtensor").mark().tuple().reduce()
                                  .stop().s);
  EXPECT_NE(e.find("expected a pickled nn.Module or a state dict"), std::string::npos) << e;
  e = state_error(PickleBytes().proto(2).ordered_dict().mark().str("q").global("torch._utils", "_rebuild_qtensor").mark()
                      .tuple().reduce().op('u').stop().s);
  EXPECT_NE(e.find("'q' is a call of torch._utils._rebuild_qtensor, not a tensor"), std::string::npos) << e;
  e = state_error(PickleBytes().proto(2).ordered_dict().mark().str("o").global("mymod", "Tensorish").op(')').op(0x81)
                      .op('u').stop().s);
  EXPECT_NE(e.find("'o' is an instance of mymod.Tensorish, expected a tensor"), std::string::npos) << e;
  e = state_error(PickleBytes().proto(2).state_dict({{"__metadata__", f32("s", 1, {1}, {1})}}).stop().s,
                  {{"s", grasp::testing::f32_bytes({1})}});
  EXPECT_NE(e.find("a tensor named '__metadata__', the key safetensors reserves"), std::string::npos) << e;
  e = state_error(PickleBytes().proto(2).ordered_dict().mark().str("n").integer(3).op('u').stop().s);
  EXPECT_NE(e.find("'n' is 3, expected a tensor"), std::string::npos) << e;
  TensorSpec c = f32("c", 1, {1}, {1});
  c.type = "ComplexFloatStorage";
  e = state_error(PickleBytes().proto(2).state_dict({{"z", c}}).stop().s, {{"c", std::string(8, '\0')}});
  EXPECT_NE(e.find("'z' is of storage type torch.ComplexFloatStorage, a dtype this does not read"), std::string::npos)
      << e;
  TensorSpec neg = f32("s", 4, {2}, {1});
  PickleBytes b;
  b.proto(2).state_dict({{"v", neg}}).stop();
  const size_t at = b.s.find("(K\x02t(K\x01t");  // hand-edit the size (2,) into (-1,)
  ASSERT_NE(at, std::string::npos);
  b.s.replace(at, 4, "(J\xff\xff\xff\xfft");
  e = state_error(b.s, {{"s", grasp::testing::f32_bytes({1, 2, 3, 4})}});
  EXPECT_NE(e.find("'v': expected its size as non-negative integers, got (-1,)"), std::string::npos) << e;
  EXPECT_TRUE(one_line(e));
}

// A small state dict in both containers (the zip as PyTorch lays it out), storages at 'cuda:0'.
TEST(TorchFile, ZipArchiveAndLegacyStreamOfAStateDict) {
  TensorSpec w = f32("0", 4, {2, 2}, {2, 1});
  w.location = "cuda:0";
  TensorSpec n = f32("1", 1, {}, {});
  n.type = "LongStorage";
  const std::string wdata = grasp::testing::f32_bytes({1.5f, -2, 3, 4}), ndata("\x2a\0\0\0\0\0\0\0", 8);
  const std::string pkl = PickleBytes().proto(2).state_dict({{"conv1.weight", w}, {"bn1.num_batches_tracked", n}}).stop().s;
  const auto zip = grasp::testing::zip_bytes(
      {{"net/data.pkl", pkl}, {"net/data/0", wdata}, {"net/data/1", ndata}, {"net/version", "3\n"}});
  w.legacy = n.legacy = true;
  const std::string lpkl = PickleBytes().proto(2).state_dict({{"conv1.weight", w}, {"bn1.num_batches_tracked", n}}).stop().s;
  const auto legacy = grasp::testing::legacy_bytes(lpkl, {{"0", 4, wdata}, {"1", 1, ndata}});
  for (const auto* bytes : {&zip, &legacy}) {
    ASSERT_TRUE(looks_like_torch_file(bytes->data(), bytes->size()));
    const TorchFile f = parse_torch_file(*bytes, "mem.pt");
    EXPECT_EQ(f.container, bytes == &zip ? "zip archive" : "legacy stream");
    ASSERT_EQ(f.tensors.size(), 2u);
    EXPECT_EQ(f.tensors.at("conv1.weight").dtype, "F32");
    EXPECT_EQ(f.tensors.at("conv1.weight").shape, (std::vector<int64_t>{2, 2}));
    EXPECT_EQ(std::string(f.tensors.at("conv1.weight").bytes.begin(), f.tensors.at("conv1.weight").bytes.end()), wdata);
    EXPECT_EQ(f.tensors.at("bn1.num_batches_tracked").dtype, "I64");
    EXPECT_EQ(f.tensors.at("bn1.num_batches_tracked").to_f64(), (std::vector<double>{42}));
    // Every truncation is one line, never a crash.
    for (size_t cut = 0; cut < bytes->size(); ++cut) {
      const std::vector<uint8_t> part(bytes->begin(), bytes->begin() + static_cast<long>(cut));
      const std::string e = error_of([&] { parse_torch_file(part, "cut.pt"); });
      EXPECT_FALSE(e.empty()) << "cut " << cut;
      EXPECT_TRUE(one_line(e)) << e;
    }
  }
  // A legacy view (view_metadata): elements [1, 3) of the root storage.
  TensorSpec v = f32("0", 4, {2}, {1});
  v.legacy = true;
  v.view = {{1, 2}};
  const auto viewed = grasp::testing::legacy_bytes(PickleBytes().proto(2).state_dict({{"v", v}}).stop().s, {{"0", 4, wdata}});
  EXPECT_EQ(parse_torch_file(viewed, "view.pt").tensors.at("v").to_f32(), (std::vector<float>{-2, 3}));
}

TEST(TorchFile, BadContainersAreOneLineEach) {
  const TensorSpec w = f32("0", 4, {4}, {1});
  const std::string pkl = PickleBytes().proto(2).state_dict({{"w", w}}).stop().s;
  const std::string data = grasp::testing::f32_bytes({1, 2, 3, 4});
  auto zip_error = [&](const std::vector<std::pair<std::string, std::string>>& entries, uint16_t method = 0) {
    return error_of([&] { parse_torch_file(grasp::testing::zip_bytes(entries, method), "z.pt"); });
  };
  std::string e = zip_error({{"a/data.pkl", pkl}, {"a/data/0", data}}, 8);
  EXPECT_NE(e.find("entry 'a/data.pkl' is compressed (method 8, deflate); only stored (uncompressed) entries are read"),
            std::string::npos)
      << e;
  e = zip_error({{"a/other.pkl", pkl}});
  EXPECT_NE(e.find("a zip archive but not a PyTorch file: no <folder>/data.pkl among its 1 entries"), std::string::npos) << e;
  e = zip_error({{"a/data.pkl", pkl}});
  EXPECT_NE(e.find("storage '0' named by the pickle is not in the archive (no a/data/0)"), std::string::npos) << e;
  e = zip_error({{"a/data.pkl", pkl}, {"a/data/0", data.substr(0, 12)}});
  EXPECT_NE(e.find("storage '0' (a/data/0) has 12 bytes, the pickle declares 4 x 4 = 16 (storage shorter than declared)"),
            std::string::npos)
      << e;
  e = zip_error({{"a/data.pkl", pkl}, {"a/data/0", data}, {"a/byteorder", "big"}});
  EXPECT_NE(e.find("only little-endian"), std::string::npos) << e;
  auto corrupt = grasp::testing::zip_bytes({{"a/data.pkl", pkl}, {"a/data/0", data}});
  corrupt[45] ^= 0x40;  // a flipped bit in the pickle (after the 30-byte local header and the 10-byte name)
  e = error_of([&] { parse_torch_file(corrupt, "z.pt"); });
  EXPECT_NE(e.find("corrupt zip archive: entry 'a/data.pkl' has CRC-32"), std::string::npos) << e;

  TensorSpec lw = w;
  lw.legacy = true;
  const std::string lpkl = PickleBytes().proto(2).state_dict({{"w", lw}}).stop().s;
  e = error_of([&] { parse_torch_file(grasp::testing::legacy_bytes(lpkl, {{"0", 3, data.substr(0, 12)}}), "l.pt"); });
  EXPECT_NE(e.find("storage '0' holds 3 elements, the pickle declares 4"), std::string::npos) << e;
  e = error_of([&] { parse_torch_file(grasp::testing::legacy_bytes(lpkl, {{"9", 4, data}}), "l.pt"); });
  EXPECT_NE(e.find("the key list names storage '9', which the pickle never uses"), std::string::npos) << e;
  e = error_of([&] { parse_torch_file(grasp::testing::legacy_bytes(lpkl, {}), "l.pt"); });
  EXPECT_NE(e.find("storage '0' is missing from the key list"), std::string::npos) << e;

  const std::string st("\x10\0\0\0\0\0\0\0{\"w\":{}}", 16);
  e = error_of([&] { parse_torch_file(std::vector<uint8_t>(st.begin(), st.end()), "w.safetensors"); });
  EXPECT_NE(e.find("w.safetensors: not a PyTorch file (expected a zip archive"), std::string::npos) << e;
  EXPECT_NE(e.find("found the bytes 10 00 00 00 00 00 00 00"), std::string::npos) << e;
  EXPECT_FALSE(looks_like_torch_file(reinterpret_cast<const uint8_t*>(st.data()), st.size()));
}
