// The PyTorch allowlist (storage types, tensor rebuild functions) and the module walk that names tensors.
#include "torch/torch_state.h"

#include <cstring>

#include "common/check.h"

namespace grasp {

namespace {

using pickle::Kind;
using pickle::kNoRef;
using pickle::Pickle;
using pickle::Ref;
using pickle::Value;

struct StorageType {
  const char* name;   // after "torch." (or "torch.cuda.")
  const char* dtype;  // "" = known, not read
  int64_t size;
};
constexpr StorageType kStorageTypes[] = {
    {"FloatStorage", "F32", 4},      {"DoubleStorage", "F64", 8},      {"HalfStorage", "F16", 2},
    {"BFloat16Storage", "BF16", 2},  {"LongStorage", "I64", 8},        {"IntStorage", "I32", 4},
    {"ShortStorage", "I16", 2},      {"CharStorage", "I8", 1},         {"ByteStorage", "U8", 1},
    {"BoolStorage", "BOOL", 1},      {"UntypedStorage", "U8", 1},      {"ComplexFloatStorage", "", 8},
    {"ComplexDoubleStorage", "", 16}, {"ComplexHalfStorage", "", 4},  {"QInt8Storage", "", 1},
    {"QUInt8Storage", "", 1},        {"QInt32Storage", "", 4},         {"QUInt4x2Storage", "", 1},
    {"QUInt2x4Storage", "", 1},
};

const StorageType* storage_type(const std::string& global) {
  std::string name;
  if (global.rfind("torch.cuda.", 0) == 0) name = global.substr(11);
  else if (global.rfind("torch.", 0) == 0) name = global.substr(6);
  else return nullptr;
  for (const auto& t : kStorageTypes)
    if (name == t.name) return &t;
  return nullptr;
}

// The functions that make tensors, interpreted by this file (never called).
constexpr const char* kRebuildTensor[] = {"torch._utils._rebuild_tensor_v2", "torch._utils._rebuild_tensor"};
constexpr const char* kRebuildParameter[] = {"torch._utils._rebuild_parameter", "torch._utils._rebuild_parameter_with_state"};
constexpr const char* kRebuildFromType = "torch._tensor._rebuild_from_type_v2";

template <size_t N>
bool one_of(const std::string& s, const char* const (&names)[N]) {
  for (const char* n : names)
    if (s == n) return true;
  return false;
}

bool is_int(const Pickle& p, Ref r) { return r != kNoRef && p.at(r).kind == Kind::Int; }

// The storage id tuple of a persistent id, or kNoRef when it is not ('storage', ...).
Ref storage_id(const Pickle& p, Ref r) {
  const Value& v = p.at(r);
  if (v.kind != Kind::PersistentId || v.items.size() != 1) return kNoRef;
  const Value& id = p.at(v.items[0]);
  if (id.kind != Kind::Tuple || id.items.empty() || !p.is_str(id.items[0], "storage")) return kNoRef;
  return v.items[0];
}

TorchStorage parse_storage(const Pickle& p, Ref id_ref) {
  const Value& id = p.at(id_ref);
  const auto& it = id.items;
  GRASP_CHECK(it.size() == 5 || it.size() == 6, p.source, ": a storage id has ", it.size(),
              " items, expected ('storage', type, key, location, numel[, view]): ", pickle::repr(p, id_ref));
  const Value& type = p.at(it[1]);
  GRASP_CHECK(type.kind == Kind::Global, p.source, ": a storage's type is ", pickle::repr(p, it[1]),
              ", expected a torch storage type such as torch.FloatStorage");
  const StorageType* known = storage_type(type.text);
  GRASP_CHECK(known, p.source, ": the storage type ", type.text,
              " is outside the allowlist (torch.FloatStorage, DoubleStorage, HalfStorage, BFloat16Storage, LongStorage, "
              "IntStorage, ShortStorage, CharStorage, ByteStorage, BoolStorage, UntypedStorage)");
  GRASP_CHECK(p.at(it[2]).kind == Kind::Str && p.at(it[3]).kind == Kind::Str && is_int(p, it[4]) &&
                  p.at(it[4]).integer >= 0,
              p.source, ": malformed storage id ", pickle::repr(p, id_ref), ", expected a string key and location and a numel >= 0");
  TorchStorage s;
  s.type = type.text;
  s.dtype = known->dtype;
  s.element_size = known->size;
  s.key = p.at(it[2]).text;
  s.location = p.at(it[3]).text;
  s.numel = p.at(it[4]).integer;
  GRASP_CHECK(s.numel <= INT64_MAX / s.element_size, p.source, ": storage '", s.key, "' declares ", s.numel,
              " elements, more than 2^63 bytes");
  return s;
}

// A tensor's view of a storage: the legacy stream's view_metadata (view_key, offset, numel), else all of it.
struct StorageView {
  TorchStorage root;
  int64_t offset = 0, numel = 0;
};
StorageView parse_view(const Pickle& p, Ref id_ref) {
  StorageView v;
  v.root = parse_storage(p, id_ref);
  v.numel = v.root.numel;
  const auto& it = p.at(id_ref).items;
  if (it.size() == 6 && p.at(it[5]).kind != Kind::None) {
    const Value& view = p.at(it[5]);
    GRASP_CHECK(view.kind == Kind::Tuple && view.items.size() == 3 && is_int(p, view.items[1]) && is_int(p, view.items[2]),
                p.source, ": malformed storage view ", pickle::repr(p, it[5]), ", expected (key, offset, numel)");
    v.offset = p.at(view.items[1]).integer;
    v.numel = p.at(view.items[2]).integer;
    GRASP_CHECK(v.offset >= 0 && v.numel >= 0 && v.offset <= v.root.numel && v.numel <= v.root.numel - v.offset,
                p.source, ": the view [", v.offset, ", +", v.numel, ") of storage '", v.root.key, "' lies beyond its ",
                v.root.numel, " elements");
  }
  return v;
}

// A tuple of non-negative integers (a size or a stride).
std::vector<int64_t> int_tuple(const Pickle& p, Ref r, const std::string& name, const char* what) {
  const Value& v = p.at(r);
  GRASP_CHECK(v.kind == Kind::Tuple, p.source, ": tensor '", name, "': expected its ", what,
              " as a tuple of integers, got ", pickle::repr(p, r));
  std::vector<int64_t> out;
  for (Ref x : v.items) {
    GRASP_CHECK(is_int(p, x) && p.at(x).integer >= 0, p.source, ": tensor '", name, "': expected its ", what,
                " as non-negative integers, got ", pickle::repr(p, r));
    out.push_back(p.at(x).integer);
  }
  return out;
}

std::string class_name(const Pickle& p, Ref callable) {
  if (callable == kNoRef) return "?";
  const Value& c = p.at(callable);
  if (c.kind == Kind::Global) return c.text;
  // The legacy stream names a module's class by persistent id ('module', cls, source_file, source).
  if (c.kind == Kind::PersistentId && c.items.size() == 1) {
    const Value& id = p.at(c.items[0]);
    if (id.kind == Kind::Tuple && id.items.size() >= 2 && p.is_str(id.items[0], "module") &&
        p.at(id.items[1]).kind == Kind::Global)
      return p.at(id.items[1]).text;
  }
  return pickle::repr(p, callable, 1);
}

class Walker {
 public:
  Walker(const Pickle& p, const std::map<std::string, TorchStorage>& storages, const TorchStorageBytes& bytes,
         uint64_t max_bytes)
      : p_(p), storages_(storages), bytes_(bytes), max_bytes_(max_bytes) {}

  TorchStateDict run() {
    root(p_.root, 0);
    return std::move(out_);
  }

 private:
  static constexpr int kMaxDepth = 64;

  // The __dict__ of an object: BUILD's state, a dict (or the dict of a (dict, slots) pair).
  Ref object_dict(Ref r) const {
    const Value& v = p_.at(r);
    if ((v.kind != Kind::Object && v.kind != Kind::Call) || v.state == kNoRef) return kNoRef;
    const Value& s = p_.at(v.state);
    if (s.kind == Kind::Dict) return v.state;
    if (s.kind == Kind::Tuple && s.items.size() == 2 && p_.at(s.items[0]).kind == Kind::Dict) return s.items[0];
    return kNoRef;
  }
  bool is_module(Ref r) const {
    const Ref d = object_dict(r);
    return d != kNoRef && (p_.dict_get(d, "_parameters") != kNoRef || p_.dict_get(d, "_modules") != kNoRef);
  }

  void root(Ref r, int depth) {
    const Value& v = p_.at(r);
    if (v.kind == Kind::Dict) {
      // A checkpoint dict that holds the weights under a well-known key.
      for (const char* key : {"state_dict", "model_state_dict", "model"}) {
        const Ref inner = p_.dict_get(r, key);
        if (inner != kNoRef && depth < 4 && (p_.at(inner).kind == Kind::Dict || is_module(inner))) return root(inner, depth + 1);
      }
      out_.root = "state dict";
      state_dict(r);
      return;
    }
    if (is_module(r)) {
      out_.root = class_name(p_, v.callable);
      module(r, "", 0);
      return;
    }
    GRASP_FAIL(p_.source, ": expected a pickled nn.Module or a state dict (a dict of name -> tensor), got ",
               pickle::repr(p_, r));
  }

  void state_dict(Ref d) {
    const auto& items = p_.at(d).items;
    for (size_t i = 0; i + 1 < items.size(); i += 2) {
      GRASP_CHECK(p_.at(items[i]).kind == Kind::Str, p_.source, ": a state dict key is ", pickle::repr(p_, items[i]),
                  ", expected a string");
      const std::string& name = p_.at(items[i]).text;
      if (p_.at(items[i + 1]).kind == Kind::None) continue;
      add(name, items[i + 1], false);
    }
  }

  void module(Ref r, const std::string& prefix, int depth) {
    GRASP_CHECK(depth <= kMaxDepth, p_.source, ": modules nest deeper than ", kMaxDepth, " levels at '", prefix,
                "' (a cycle?)");
    spend(prefix);
    const Ref d = object_dict(r);
    std::set<std::string> not_persistent;
    if (const Ref s = p_.dict_get(d, "_non_persistent_buffers_set"); s != kNoRef && p_.at(s).kind == Kind::Set)
      for (Ref x : p_.at(s).items)
        if (p_.at(x).kind == Kind::Str) not_persistent.insert(p_.at(x).text);
    for (const char* group : {"_parameters", "_buffers"}) {
      const Ref g = p_.dict_get(d, group);
      if (g == kNoRef) continue;
      GRASP_CHECK(p_.at(g).kind == Kind::Dict, p_.source, ": module '", prefix, "': ", group, " is ",
                  pickle::repr(p_, g, 1), ", expected an OrderedDict");
      const auto& items = p_.at(g).items;
      for (size_t i = 0; i + 1 < items.size(); i += 2) {
        GRASP_CHECK(p_.at(items[i]).kind == Kind::Str, p_.source, ": module '", prefix, "': a ", group, " key is ",
                    pickle::repr(p_, items[i]), ", expected a string");
        const std::string& key = p_.at(items[i]).text;
        if (p_.at(items[i + 1]).kind == Kind::None) continue;  // registered as None: not in state_dict()
        if (group[1] == 'b' && not_persistent.count(key)) continue;
        add(prefix + key, items[i + 1], group[1] == 'p');
      }
    }
    const Ref m = p_.dict_get(d, "_modules");
    if (m == kNoRef) return;
    GRASP_CHECK(p_.at(m).kind == Kind::Dict, p_.source, ": module '", prefix, "': _modules is ", pickle::repr(p_, m, 1),
                ", expected an OrderedDict");
    const auto& items = p_.at(m).items;
    for (size_t i = 0; i + 1 < items.size(); i += 2) {
      GRASP_CHECK(p_.at(items[i]).kind == Kind::Str, p_.source, ": module '", prefix, "': a _modules key is ",
                  pickle::repr(p_, items[i]), ", expected a string");
      const std::string name = prefix + p_.at(items[i]).text;
      const Ref child = items[i + 1];
      if (p_.at(child).kind == Kind::None) continue;
      GRASP_CHECK(is_module(child), p_.source, ": '", name, "' in _modules is ", pickle::repr(p_, child, 1),
                  ", expected a module (an object whose state has _parameters / _modules)");
      module(child, name + ".", depth + 1);
    }
  }

  // Every module visit and tensor entry costs one unit of a budget of twice the pickle's size: a tree
  // costs at least a byte per entry, so only submodules shared in a loop of loops (exponential work) run out.
  void spend(const std::string& where) {
    GRASP_CHECK(++spent_ <= 2 * p_.end + 64, p_.source, ": the module tree visits more entries than twice the pickle's ",
                p_.end, " bytes (at '", where, "'): submodules shared over and over; refused");
  }

  // The tensor that `r` rebuilds, under `name`.
  void add(const std::string& name, Ref r, bool parameter) {
    spend(name);
    GRASP_CHECK(name != "__metadata__", p_.source, ": a tensor named '__metadata__', the key safetensors reserves for "
                "its metadata; cannot convert");
    for (int hop = 0; hop < 8; ++hop) {
      const Value& v = p_.at(r);
      GRASP_CHECK(v.kind == Kind::Call, p_.source, ": '", name, "' is ",
                  v.kind == Kind::Object ? "an instance of " + class_name(p_, v.callable) : pickle::repr(p_, r, 1),
                  ", expected a tensor (torch._utils._rebuild_tensor_v2)");
      const std::string f = class_name(p_, v.callable);
      const auto& args = p_.at(v.args).items;
      if (one_of(f, kRebuildParameter) && !args.empty()) {
        parameter = true;
        r = args[0];
        continue;
      }
      if (f == kRebuildFromType && args.size() == 4 && p_.at(args[2]).kind == Kind::Tuple) {
        // _rebuild_from_type_v2(func, type, args, state): func(*args) as a plain tensor.
        const Ref func = args[0], inner = args[2];
        GRASP_CHECK(p_.at(func).kind == Kind::Global && one_of(p_.at(func).text, kRebuildTensor), p_.source, ": '", name,
                    "' is rebuilt by ", class_name(p_, func), ", expected torch._utils._rebuild_tensor_v2");
        return build(name, p_.at(inner).items, parameter);
      }
      GRASP_CHECK(one_of(f, kRebuildTensor), p_.source, ": '", name, "' is a call of ", f,
                  ", not a tensor: only torch._utils._rebuild_tensor_v2 / _rebuild_parameter make tensors here (nothing is "
                  "called)");
      return build(name, args, parameter);
    }
    GRASP_FAIL(p_.source, ": '", name, "' nests tensor rebuild calls more than 8 deep");
  }

  // _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata]).
  void build(const std::string& name, const std::vector<Ref>& args, bool parameter) {
    GRASP_CHECK(args.size() >= 4, p_.source, ": tensor '", name, "' has ", args.size(),
                " rebuild arguments, expected (storage, offset, size, stride, ...)");
    const Ref id = storage_id(p_, args[0]);
    GRASP_CHECK(id != kNoRef, p_.source, ": tensor '", name, "': its storage is ", pickle::repr(p_, args[0], 2),
                ", expected a persistent id ('storage', ...)");
    const StorageView view = parse_view(p_, id);
    GRASP_CHECK(is_int(p_, args[1]) && p_.at(args[1]).integer >= 0, p_.source, ": tensor '", name,
                "': expected a storage offset >= 0, got ", pickle::repr(p_, args[1]));
    const int64_t offset = p_.at(args[1]).integer;
    const std::vector<int64_t> shape = int_tuple(p_, args[2], name, "size");
    const std::vector<int64_t> stride = int_tuple(p_, args[3], name, "stride");
    GRASP_CHECK(shape.size() == stride.size(), p_.source, ": tensor '", name, "' has size ", shape, " but stride ", stride);
    const TorchStorage& s = view.root;
    GRASP_CHECK(!s.dtype.empty(), p_.source, ": tensor '", name, "' is of storage type ", s.type,
                ", a dtype this does not read (F32 F64 F16 BF16 I64 I32 I16 I8 U8 BOOL)");
    int64_t numel = 1, last = 0;  // last: the largest element index the view reaches
    for (size_t i = 0; i < shape.size(); ++i) {
      int64_t reach = 0;
      GRASP_CHECK(!__builtin_mul_overflow(numel, shape[i], &numel), p_.source, ": tensor '", name, "' of size ", shape,
                  " has more than 2^63 elements");
      if (shape[i] > 0)
        GRASP_CHECK(!__builtin_mul_overflow(shape[i] - 1, stride[i], &reach) && !__builtin_add_overflow(last, reach, &last),
                    p_.source, ": tensor '", name, "' of size ", shape, " and stride ", stride, " overflows");
    }
    StoredTensor t;
    t.dtype = s.dtype;
    t.shape = shape;
    if (numel > 0) {
      GRASP_CHECK(offset <= view.numel && last < view.numel - offset, p_.source, ": tensor '", name, "' of size ", shape,
                  " and stride ", stride, " at offset ", offset, " needs ", offset + last + 1, " elements of storage '",
                  s.key, "', which has ", view.numel, " (storage shorter than the tensor)");
      GRASP_CHECK(numel <= view.numel, p_.source, ": tensor '", name, "' of size ", shape, " and stride ", stride,
                  " reads storage '", s.key, "' (", view.numel,
                  " elements) more than once (an expanded view); refused, it would multiply memory: save a .contiguous() copy");
      const uint64_t nbytes = static_cast<uint64_t>(numel) * static_cast<uint64_t>(s.element_size);
      GRASP_CHECK(nbytes <= max_bytes_ - used_, p_.source, ": the tensors need more than ", max_bytes_,
                  " bytes (at '", name, "'), more than this file can hold; refused");
      used_ += nbytes;
      const uint8_t* base = storage(s) + (view.offset + offset) * s.element_size;
      t.bytes.resize(static_cast<size_t>(nbytes));
      gather(base, shape, stride, s.element_size, t.bytes.data());
    }
    out_.tensors.insert_or_assign(name, std::move(t));
    if (parameter) out_.parameters.insert(name);
    else out_.parameters.erase(name);
  }

  const uint8_t* storage(const TorchStorage& s) {
    auto it = cache_.find(s.key);
    if (it != cache_.end()) return it->second;
    auto declared = storages_.find(s.key);
    GRASP_CHECK(declared != storages_.end(), p_.source, ": storage '", s.key, "' is not declared");
    return cache_[s.key] = bytes_(declared->second);
  }

  // Row-major copy of a strided view (every stride >= 0, all indices checked in bounds by the caller).
  static void gather(const uint8_t* base, const std::vector<int64_t>& shape, const std::vector<int64_t>& stride,
                     int64_t es, uint8_t* out) {
    const size_t nd = shape.size();
    bool contiguous = true;
    int64_t expect = 1;
    for (size_t i = nd; i-- > 0;) {
      if (shape[i] != 1 && stride[i] != expect) contiguous = false;
      expect *= shape[i];
    }
    int64_t numel = expect;
    if (contiguous) {
      std::memcpy(out, base, static_cast<size_t>(numel * es));
      return;
    }
    std::vector<int64_t> idx(nd, 0);
    int64_t at = 0;  // element offset of idx
    for (int64_t n = 0; n < numel; ++n) {
      std::memcpy(out + n * es, base + at * es, static_cast<size_t>(es));
      for (size_t d = nd; d-- > 0;) {
        if (++idx[d] < shape[d]) {
          at += stride[d];
          break;
        }
        at -= (shape[d] - 1) * stride[d];
        idx[d] = 0;
      }
    }
  }

  const Pickle& p_;
  const std::map<std::string, TorchStorage>& storages_;
  const TorchStorageBytes& bytes_;
  uint64_t max_bytes_, used_ = 0, spent_ = 0;
  std::map<std::string, const uint8_t*> cache_;
  TorchStateDict out_;
};

}  // namespace

std::map<std::string, TorchStorage> torch_storages(const pickle::Pickle& p) {
  std::map<std::string, TorchStorage> out;
  for (Ref r = 0; r < p.values.size(); ++r) {
    const Ref id = storage_id(p, r);
    if (id == kNoRef) continue;
    const TorchStorage s = parse_storage(p, id);
    auto [it, fresh] = out.emplace(s.key, s);
    GRASP_CHECK(fresh || (it->second.type == s.type && it->second.numel == s.numel), p.source, ": storage '", s.key,
                "' is declared twice, as ", it->second.type, " of ", it->second.numel, " elements and as ", s.type, " of ",
                s.numel);
  }
  return out;
}

TorchStateDict torch_state_dict(const pickle::Pickle& p, const std::map<std::string, TorchStorage>& storages,
                                const TorchStorageBytes& bytes, uint64_t max_bytes) {
  return Walker(p, storages, bytes, max_bytes).run();
}

}  // namespace grasp
