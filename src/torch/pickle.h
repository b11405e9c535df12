// An inert pickle machine: runs protocol 2-5 opcodes into a value table and never calls what it names.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace grasp::pickle {

// A value is an index into Pickle::values: values refer to each other by index, so shared and even
// cyclic values (the memo allows both) cost nothing and are freed with the table, never recursively.
using Ref = uint32_t;
inline constexpr Ref kNoRef = 0xFFFFFFFFu;

enum class Kind : uint8_t {
  None,
  Bool,
  Int,     // fits int64
  BigInt,  // LONG1 / LONG4 wider than int64: `text` holds the little-endian two's-complement bytes
  Float,
  Str,    // text, as stored (UTF-8 for BINUNICODE)
  Bytes,  // text
  Tuple,
  List,
  Dict,  // items: key, value, key, value, ... in pickle order (a later equal key wins, as in Python)
  Set,   // set and frozenset
  Global,        // GLOBAL / STACK_GLOBAL: text "module.name"; never imported
  Object,        // NEWOBJ / NEWOBJ_EX: an instance of `callable` with `args`, never constructed
  Call,          // REDUCE of a callable this file does not evaluate: the record callable(*args), never run
  PersistentId,  // BINPERSID / PERSID: items[0] is the id (PyTorch: a storage, or a module class)
};

struct Value {
  Kind kind = Kind::None;
  int64_t integer = 0;     // Bool, Int
  double real = 0;         // Float
  std::string text;        // Str, Bytes, BigInt, Global
  std::vector<Ref> items;  // Tuple / List / Set elements, Dict pairs, PersistentId's id; Object / Call: APPENDs
  Ref callable = kNoRef;   // Object, Call
  Ref args = kNoRef;       // Object, Call: a Tuple
  Ref kwargs = kNoRef;     // Object from NEWOBJ_EX: a Dict
  Ref state = kNoRef;      // BUILD's argument (an object's __dict__, usually a Dict)
  Ref entries = kNoRef;    // Object / Call: a Dict of the SETITEMs applied to it
};

// One unpickled object: the value table, the root and where the pickle ended.
struct Pickle {
  std::vector<Value> values;
  Ref root = kNoRef;
  size_t end = 0;    // offset (from the pickle's first byte) just after STOP
  int protocol = 0;  // from PROTO (0 when absent)
  std::string source;  // for messages: "FILE (archive/data.pkl)"

  const Value& at(Ref r) const;  // throws for kNoRef / out of range
  // The value of the last entry of Dict `dict` whose key is the string `key`; kNoRef when none.
  Ref dict_get(Ref dict, std::string_view key) const;
  bool is_str(Ref r, std::string_view s) const;
};

// The most values one pickle may create (a whole-model pickle of 2 MB of weights makes about 10k).
inline constexpr size_t kMaxValues = size_t{1} << 24;

// Runs the pickle that starts at data[0] until its STOP (bytes after it are not read). Accepted:
// every protocol 2-5 opcode but EXT1/2/4 (the extension registry) and NEXT_BUFFER / READONLY_BUFFER
// (out-of-band buffers), plus the protocol 0/1 opcodes INT, LONG, FLOAT, GET, PUT, PERSID and the
// binary ones. Nothing is imported or called: REDUCE of collections.OrderedDict, builtins.set and
// builtins.frozenset builds the Dict / Set here (the only callables evaluated, by this code); REDUCE of
// anything else makes an inert Call record. Throws grasp::Error naming `source`, the opcode and its
// byte offset (offset = base_offset + position) for an unknown or unsupported opcode, truncation, a
// string that is not UTF-8 (Python would refuse it too; a name must be writable as JSON), a
// stack or memo misuse, a length beyond the input, or more than kMaxValues values. Memory is linear
// in `size`: every length is checked against the bytes left before anything is allocated.
Pickle parse(const uint8_t* data, size_t size, const std::string& source, size_t base_offset = 0);

// True when `s` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF).
bool is_utf8(std::string_view s);

// "BINUNICODE", "REDUCE", ...; nullptr for a byte that is no pickle opcode.
const char* opcode_name(uint8_t op);
const char* kind_name(Kind kind);  // "none", "int", "str", "dict", "call", ...
// A short Python-like rendering for messages: posix.system('touch x'), OrderedDict{...}; bounded in
// depth and length, non-printable bytes escaped.
std::string repr(const Pickle& p, Ref r, int depth = 3);

}  // namespace grasp::pickle
