// The inert pickle machine: each opcode checked against the bytes and the stack, nothing imported or called.
#include "torch/pickle.h"

#include <cstring>
#include <initializer_list>
#include <unordered_map>

#include "common/check.h"

namespace grasp::pickle {

namespace {

struct OpInfo {
  uint8_t code;
  const char* name;
};
constexpr OpInfo kOpcodes[] = {
    {'(', "MARK"},          {'.', "STOP"},           {'0', "POP"},             {'1', "POP_MARK"},
    {'2', "DUP"},           {'F', "FLOAT"},          {'I', "INT"},             {'J', "BININT"},
    {'K', "BININT1"},       {'L', "LONG"},           {'M', "BININT2"},         {'N', "NONE"},
    {'P', "PERSID"},        {'Q', "BINPERSID"},      {'R', "REDUCE"},          {'S', "STRING"},
    {'T', "BINSTRING"},     {'U', "SHORT_BINSTRING"}, {'V', "UNICODE"},        {'X', "BINUNICODE"},
    {'a', "APPEND"},        {'b', "BUILD"},          {'c', "GLOBAL"},          {'d', "DICT"},
    {'}', "EMPTY_DICT"},    {'e', "APPENDS"},        {'g', "GET"},             {'h', "BINGET"},
    {'i', "INST"},          {'j', "LONG_BINGET"},    {'l', "LIST"},            {']', "EMPTY_LIST"},
    {'o', "OBJ"},           {'p', "PUT"},            {'q', "BINPUT"},          {'r', "LONG_BINPUT"},
    {'s', "SETITEM"},       {'t', "TUPLE"},          {')', "EMPTY_TUPLE"},     {'u', "SETITEMS"},
    {'G', "BINFLOAT"},      {0x80, "PROTO"},         {0x81, "NEWOBJ"},         {0x82, "EXT1"},
    {0x83, "EXT2"},         {0x84, "EXT4"},          {0x85, "TUPLE1"},         {0x86, "TUPLE2"},
    {0x87, "TUPLE3"},       {0x88, "NEWTRUE"},       {0x89, "NEWFALSE"},       {0x8a, "LONG1"},
    {0x8b, "LONG4"},        {'B', "BINBYTES"},       {'C', "SHORT_BINBYTES"},  {0x8c, "SHORT_BINUNICODE"},
    {0x8d, "BINUNICODE8"},  {0x8e, "BINBYTES8"},     {0x8f, "EMPTY_SET"},      {0x90, "ADDITEMS"},
    {0x91, "FROZENSET"},    {0x92, "NEWOBJ_EX"},     {0x93, "STACK_GLOBAL"},   {0x94, "MEMOIZE"},
    {0x95, "FRAME"},        {0x96, "BYTEARRAY8"},    {0x97, "NEXT_BUFFER"},    {0x98, "READONLY_BUFFER"},
};

// Python 2 module names that protocol 0-2 pickles use (Python's fix_imports maps them the same way).
std::string fix_module(const std::string& m) {
  if (m == "__builtin__") return "builtins";
  if (m == "copy_reg") return "copyreg";
  return m;
}

class Machine {
 public:
  Machine(const uint8_t* data, size_t size, const std::string& source, size_t base)
      : data_(data), size_(size), base_(base) {
    out_.source = source;
  }

  Pickle run() {
    while (true) {
      GRASP_CHECK(pos_ < size_, out_.source, ": truncated pickle: it ends at byte ", base_ + pos_, " without STOP");
      op_at_ = pos_;
      op_ = data_[pos_++];
      if (step()) break;
    }
    out_.end = pos_;
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    const char* name = opcode_name(op_);
    GRASP_FAIL(out_.source, ": pickle opcode ", name ? name : "?", " at byte ", base_ + op_at_, ": ", what);
  }

  // --- input ---
  const uint8_t* take(uint64_t n) {
    if (n > size_ - pos_)
      fail(str_cat("truncated: needs ", n, " bytes, ", size_ - pos_, " left"));
    const uint8_t* p = data_ + pos_;
    pos_ += static_cast<size_t>(n);
    return p;
  }
  uint64_t le(int bytes) {
    const uint8_t* p = take(static_cast<uint64_t>(bytes));
    uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  std::string line() {  // protocol 0 argument: up to '\n'
    const void* nl = std::memchr(data_ + pos_, '\n', size_ - pos_);
    if (!nl) fail("truncated: no end of line");
    const size_t n = static_cast<size_t>(static_cast<const uint8_t*>(nl) - (data_ + pos_));
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n + 1;
    if (!s.empty() && s.back() == '\r') s.pop_back();
    return s;
  }
  int64_t decimal(const std::string& s) {
    const bool neg = !s.empty() && s[0] == '-';
    std::string digits = s.substr(!s.empty() && (s[0] == '-' || s[0] == '+') ? 1 : 0);
    if (!digits.empty() && digits.back() == 'L') digits.pop_back();  // protocol 0 LONG "12L"
    if (digits.empty() || digits.size() > 18 || digits.find_first_not_of("0123456789") != std::string::npos)
      fail(str_cat("expected a decimal integer within +-10^18, got '", s.substr(0, 40), "'"));
    const int64_t v = std::stoll(digits);
    return neg ? -v : v;
  }

  // --- values ---
  Ref add(Value v) {
    if (out_.values.size() >= kMaxValues) fail(str_cat("more than ", kMaxValues, " values (not a checkpoint this reads)"));
    out_.values.push_back(std::move(v));
    return static_cast<Ref>(out_.values.size() - 1);
  }
  Ref add_kind(Kind k) {
    Value v;
    v.kind = k;
    return add(std::move(v));
  }
  Ref add_int(int64_t i, Kind k = Kind::Int) {
    Value v;
    v.kind = k;
    v.integer = i;
    return add(std::move(v));
  }
  Ref add_text(Kind k, const uint8_t* p, uint64_t n) {
    Value v;
    v.kind = k;
    v.text.assign(reinterpret_cast<const char*>(p), static_cast<size_t>(n));
    if (k == Kind::Str && !is_utf8(v.text)) fail("the string is not valid UTF-8");
    return add(std::move(v));
  }
  Value& val(Ref r) { return out_.values[r]; }

  // --- stack; nothing below the innermost MARK may be popped (Python's "stack underflow") ---
  size_t fence() const { return marks_.empty() ? 0 : marks_.back(); }
  void push(Ref r) { stack_.push_back(r); }
  Ref pop() {
    if (stack_.size() <= fence()) fail("the stack is empty (above the last MARK)");
    const Ref r = stack_.back();
    stack_.pop_back();
    return r;
  }
  Ref top() {
    if (stack_.size() <= fence()) fail("the stack is empty (above the last MARK)");
    return stack_.back();
  }
  std::vector<Ref> pop_mark() {  // the items above the innermost MARK, the MARK removed
    if (marks_.empty()) fail("no MARK before it");
    const size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Ref> items(stack_.begin() + static_cast<long>(m), stack_.end());
    stack_.resize(m);
    return items;
  }
  // The value below the popped items that they go into: a List / Dict / Set, or an inert Object / Call.
  Ref target(std::initializer_list<Kind> kinds) {
    const Ref r = top();
    const Kind k = val(r).kind;
    for (Kind want : kinds)
      if (k == want) return r;
    fail(str_cat("expected a ", kind_name(*kinds.begin()), " to add to, got a ", kind_name(k)));
  }

  void append_items(Ref list, const std::vector<Ref>& items) {
    auto& v = val(list).items;
    v.insert(v.end(), items.begin(), items.end());
  }
  void set_items(Ref dict, const std::vector<Ref>& kv) {
    if (kv.size() % 2 != 0) fail(str_cat("expected key-value pairs, got ", kv.size(), " items"));
    Ref d = dict;
    if (val(dict).kind != Kind::Dict) {  // an Object / Call: keep its SETITEMs in a Dict of its own
      if (val(dict).entries == kNoRef) {
        const Ref e = add_kind(Kind::Dict);
        val(dict).entries = e;
      }
      d = val(dict).entries;
    }
    append_items(d, kv);
  }
  Ref tuple_of(std::vector<Ref> items) {
    const Ref t = add_kind(Kind::Tuple);
    val(t).items = std::move(items);
    return t;
  }

  void memo_put(uint64_t index) {
    if (index > 0xFFFFFFFFu) fail("memo index beyond 2^32");
    memo_[static_cast<uint32_t>(index)] = top();
  }
  void memo_get(uint64_t index) {
    auto it = index <= 0xFFFFFFFFu ? memo_.find(static_cast<uint32_t>(index)) : memo_.end();
    if (it == memo_.end()) fail(str_cat("memo index ", index, " was never stored"));
    push(it->second);
  }

  // LONG1 / LONG4: little-endian two's complement of n bytes.
  Ref long_value(uint64_t n) {
    const uint8_t* p = take(n);
    while (n > 8 && ((p[n - 1] == 0 && !(p[n - 2] & 0x80)) || (p[n - 1] == 0xff && (p[n - 2] & 0x80)))) --n;
    if (n <= 8) {
      uint64_t u = 0;
      for (size_t i = n; i-- > 0;) u = (u << 8) | p[i];
      if (n > 0 && n < 8 && (p[n - 1] & 0x80)) u |= ~uint64_t{0} << (8 * n);
      int64_t s;
      std::memcpy(&s, &u, 8);
      return add_int(s);
    }
    return add_text(Kind::BigInt, p, n);
  }

  // REDUCE: collections.OrderedDict and builtins.set / frozenset are built here; all else is recorded.
  Ref reduce(Ref callable, Ref args) {
    const std::string name = val(callable).kind == Kind::Global ? val(callable).text : "";
    const std::vector<Ref> a = val(args).items;
    if (!name.empty()) {
      const bool is_set = name == "builtins.set" || name == "builtins.frozenset";
      if (name == "collections.OrderedDict" && a.empty()) return add_kind(Kind::Dict);
      if (is_set && a.empty()) return add_kind(Kind::Set);
      if (is_set && a.size() == 1 && (val(a[0]).kind == Kind::List || val(a[0]).kind == Kind::Tuple ||
                                      val(a[0]).kind == Kind::Set)) {
        const std::vector<Ref> elems = val(a[0]).items;
        const Ref s = add_kind(Kind::Set);
        val(s).items = elems;
        return s;
      }
      if (name == "collections.OrderedDict" && a.size() == 1 && val(a[0]).kind == Kind::List) {
        std::vector<Ref> kv;
        for (Ref pair : val(a[0]).items) {
          const Value& pv = val(pair);
          if ((pv.kind != Kind::Tuple && pv.kind != Kind::List) || pv.items.size() != 2)
            fail("OrderedDict(...) expects a list of (key, value) pairs");
          kv.push_back(pv.items[0]);
          kv.push_back(pv.items[1]);
        }
        const Ref d = add_kind(Kind::Dict);
        val(d).items = std::move(kv);
        return d;
      }
    }
    Value call;
    call.kind = Kind::Call;
    call.callable = callable;
    call.args = args;
    return add(std::move(call));
  }

  // One opcode; true at STOP.
  bool step() {
    switch (op_) {
      case 0x80: {  // PROTO
        const uint64_t p = le(1);
        if (p > 5) fail(str_cat("protocol ", p, " is newer than 5, the newest this reads"));
        out_.protocol = static_cast<int>(p);
        return false;
      }
      case 0x95: {  // FRAME: a length prefix for what follows; the bytes are read as they come
        const uint64_t n = le(8);
        if (n > size_ - pos_) fail(str_cat("truncated: a frame of ", n, " bytes, ", size_ - pos_, " left"));
        return false;
      }
      case '.': {  // STOP
        out_.root = pop();
        return true;
      }
      case '(': marks_.push_back(stack_.size()); return false;
      case '0': pop(); return false;
      case '1': pop_mark(); return false;
      case '2': push(top()); return false;

      case 'N': push(add_kind(Kind::None)); return false;
      case 0x88: push(add_int(1, Kind::Bool)); return false;
      case 0x89: push(add_int(0, Kind::Bool)); return false;
      case 'J': {
        const uint32_t u = static_cast<uint32_t>(le(4));
        int32_t s;
        std::memcpy(&s, &u, 4);
        push(add_int(s));
        return false;
      }
      case 'K': push(add_int(static_cast<int64_t>(le(1)))); return false;
      case 'M': push(add_int(static_cast<int64_t>(le(2)))); return false;
      case 0x8a: push(long_value(le(1))); return false;
      case 0x8b: {
        const uint32_t u = static_cast<uint32_t>(le(4));
        int32_t n;
        std::memcpy(&n, &u, 4);
        if (n < 0) fail(str_cat("negative length ", n));
        push(long_value(static_cast<uint64_t>(n)));
        return false;
      }
      case 'I': {  // INT (protocol 0): "01" / "00" are True / False
        const std::string s = line();
        if (s == "01" || s == "00") push(add_int(s == "01", Kind::Bool));
        else push(add_int(decimal(s)));
        return false;
      }
      case 'L': push(add_int(decimal(line()))); return false;
      case 'G': {  // BINFLOAT: big-endian
        const uint8_t* p = take(8);
        uint64_t u = 0;
        for (int i = 0; i < 8; ++i) u = (u << 8) | p[i];
        Value v;
        v.kind = Kind::Float;
        std::memcpy(&v.real, &u, 8);
        push(add(std::move(v)));
        return false;
      }
      case 'F': {
        const std::string s = line();
        char* end = nullptr;
        Value v;
        v.kind = Kind::Float;
        v.real = std::strtod(s.c_str(), &end);
        if (s.empty() || end != s.c_str() + s.size()) fail(str_cat("expected a float, got '", s.substr(0, 40), "'"));
        push(add(std::move(v)));
        return false;
      }

      case 'T': {  // BINSTRING: signed 4-byte length
        const uint32_t u = static_cast<uint32_t>(le(4));
        if (u > 0x7FFFFFFFu) fail("negative length");
        const uint8_t* p = take(u);
        push(add_text(Kind::Str, p, u));
        return false;
      }
      case 'U': case 0x8c: {  // SHORT_BINSTRING, SHORT_BINUNICODE
        const uint64_t n = le(1);
        const uint8_t* p = take(n);
        push(add_text(Kind::Str, p, n));
        return false;
      }
      case 'X': case 0x8d: {  // BINUNICODE, BINUNICODE8
        const uint64_t n = le(op_ == 'X' ? 4 : 8);
        const uint8_t* p = take(n);
        push(add_text(Kind::Str, p, n));
        return false;
      }
      case 'C': case 'B': case 0x8e: case 0x96: {  // SHORT_BINBYTES, BINBYTES, BINBYTES8, BYTEARRAY8
        const uint64_t n = le(op_ == 'C' ? 1 : op_ == 'B' ? 4 : 8);
        const uint8_t* p = take(n);
        push(add_text(Kind::Bytes, p, n));
        return false;
      }

      case ')': push(add_kind(Kind::Tuple)); return false;
      case 't': push(tuple_of(pop_mark())); return false;
      case 0x85: case 0x86: case 0x87: {  // TUPLE1..3
        std::vector<Ref> items(static_cast<size_t>(op_ - 0x84));
        for (size_t i = items.size(); i-- > 0;) items[i] = pop();
        push(tuple_of(std::move(items)));
        return false;
      }
      case ']': push(add_kind(Kind::List)); return false;
      case 'l': {
        std::vector<Ref> items = pop_mark();
        const Ref l = add_kind(Kind::List);
        val(l).items = std::move(items);
        push(l);
        return false;
      }
      case 'a': {
        const Ref x = pop();
        append_items(target({Kind::List, Kind::Object, Kind::Call}), {x});
        return false;
      }
      case 'e': {
        const std::vector<Ref> items = pop_mark();
        append_items(target({Kind::List, Kind::Object, Kind::Call}), items);
        return false;
      }
      case '}': push(add_kind(Kind::Dict)); return false;
      case 'd': {
        std::vector<Ref> kv = pop_mark();
        const Ref d = add_kind(Kind::Dict);
        set_items(d, kv);
        push(d);
        return false;
      }
      case 's': {
        const Ref v = pop(), k = pop();
        set_items(target({Kind::Dict, Kind::Object, Kind::Call}), {k, v});
        return false;
      }
      case 'u': {
        const std::vector<Ref> kv = pop_mark();
        set_items(target({Kind::Dict, Kind::Object, Kind::Call}), kv);
        return false;
      }
      case 0x8f: push(add_kind(Kind::Set)); return false;
      case 0x90: {
        const std::vector<Ref> items = pop_mark();
        append_items(target({Kind::Set}), items);
        return false;
      }
      case 0x91: {
        std::vector<Ref> items = pop_mark();
        const Ref s = add_kind(Kind::Set);
        val(s).items = std::move(items);
        push(s);
        return false;
      }

      case 'c': {  // GLOBAL "module\nname\n": named, never imported
        const std::string module = fix_module(line());
        const std::string name = line();
        if (!is_utf8(module) || !is_utf8(name)) fail("the global's name is not valid UTF-8");
        Value g;
        g.kind = Kind::Global;
        g.text = module + "." + name;
        push(add(std::move(g)));
        return false;
      }
      case 0x93: {  // STACK_GLOBAL
        const Ref name = pop(), module = pop();
        if (val(name).kind != Kind::Str || val(module).kind != Kind::Str) fail("expected two strings (module, name)");
        Value g;
        g.kind = Kind::Global;
        g.text = fix_module(val(module).text) + "." + val(name).text;
        push(add(std::move(g)));
        return false;
      }
      case 'R': {
        const Ref args = pop(), callable = pop();
        if (val(args).kind != Kind::Tuple) fail(str_cat("expected a tuple of arguments, got a ", kind_name(val(args).kind)));
        push(reduce(callable, args));
        return false;
      }
      case 0x81: case 0x92: {  // NEWOBJ, NEWOBJ_EX: an inert instance
        const Ref kwargs = op_ == 0x92 ? pop() : kNoRef;
        const Ref args = pop(), cls = pop();
        if (val(args).kind != Kind::Tuple) fail(str_cat("expected a tuple of arguments, got a ", kind_name(val(args).kind)));
        if (kwargs != kNoRef && val(kwargs).kind != Kind::Dict) fail("expected a dict of keyword arguments");
        Value o;
        o.kind = Kind::Object;
        o.callable = cls;
        o.args = args;
        o.kwargs = kwargs;
        push(add(std::move(o)));
        return false;
      }
      case 'b': {  // BUILD: recorded as the target's state (Python would call __setstate__)
        const Ref state = pop();
        const Ref t = top();
        const Kind k = val(t).kind;
        if (k != Kind::Object && k != Kind::Call && k != Kind::Dict && k != Kind::List && k != Kind::Set)
          fail(str_cat("expected an object to give its state to, got a ", kind_name(k)));
        val(t).state = state;
        return false;
      }

      case 'q': memo_put(le(1)); return false;
      case 'r': memo_put(le(4)); return false;
      case 'p': memo_put(static_cast<uint64_t>(decimal(line()))); return false;
      case 0x94: memo_put(memo_.size()); return false;
      case 'h': memo_get(le(1)); return false;
      case 'j': memo_get(le(4)); return false;
      case 'g': {
        const int64_t i = decimal(line());
        memo_get(i < 0 ? ~uint64_t{0} : static_cast<uint64_t>(i));
        return false;
      }

      case 'Q': case 'P': {  // BINPERSID, PERSID: the id is kept, the caller interprets it
        Ref id;
        if (op_ == 'Q') {
          id = pop();
        } else {
          const std::string s = line();
          id = add_text(Kind::Str, reinterpret_cast<const uint8_t*>(s.data()), s.size());
        }
        const Ref p = add_kind(Kind::PersistentId);
        val(p).items = {id};
        push(p);
        return false;
      }

      case 'S': case 'V': fail("not supported (protocol 0 quoted strings)");
      case 'i': case 'o': fail("not supported (protocol 0/1 instances)");
      case 0x82: case 0x83: case 0x84: fail("not supported (the copyreg extension registry)");
      case 0x97: case 0x98: fail("not supported (out-of-band buffers)");
      default: break;
    }
    GRASP_FAIL(out_.source, ": unknown pickle opcode 0x", "0123456789abcdef"[op_ >> 4], "0123456789abcdef"[op_ & 15],
               " at byte ", base_ + op_at_, " (not a pickle, or corrupt)");
  }

  const uint8_t* data_;
  size_t size_, base_;
  size_t pos_ = 0, op_at_ = 0;
  uint8_t op_ = 0;
  Pickle out_;
  std::vector<Ref> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint32_t, Ref> memo_;
};

void quote(std::string& out, const std::string& s, size_t max) {
  out += '\'';
  for (size_t i = 0; i < s.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += "0123456789abcdef"[c >> 4];
      out += "0123456789abcdef"[c & 15];
    }
  }
  if (s.size() > max) out += "...";
  out += '\'';
}

void render(const Pickle& p, Ref r, int depth, std::string& out) {
  if (out.size() > 400) return;
  if (r == kNoRef || r >= p.values.size()) {
    out += "?";
    return;
  }
  const Value& v = p.values[r];
  auto list = [&](const std::vector<Ref>& items, const char* open, const char* close, bool pairs) {
    out += open;
    if (depth <= 0 && !items.empty()) {
      out += "...";
    } else {
      for (size_t i = 0; i < items.size(); ++i) {
        if (out.size() > 400) {
          out += "...";
          break;
        }
        if (i) out += pairs && i % 2 ? ": " : ", ";
        render(p, items[i], depth - 1, out);
      }
    }
    out += close;
  };
  switch (v.kind) {
    case Kind::None: out += "None"; break;
    case Kind::Bool: out += v.integer ? "True" : "False"; break;
    case Kind::Int: out += std::to_string(v.integer); break;
    case Kind::BigInt: out += str_cat("<", v.text.size(), "-byte int>"); break;
    case Kind::Float: out += str_cat(v.real); break;
    case Kind::Str: quote(out, v.text, 60); break;
    case Kind::Bytes: out += "b"; quote(out, v.text, 60); break;
    case Kind::Tuple: list(v.items, "(", v.items.size() == 1 ? ",)" : ")", false); break;
    case Kind::List: list(v.items, "[", "]", false); break;
    case Kind::Set: list(v.items, "{", "}", false); break;
    case Kind::Dict: list(v.items, "{", "}", true); break;
    case Kind::Global: out += v.text; break;
    case Kind::PersistentId: out += "persistent_id"; list(v.items, "(", ")", false); break;
    case Kind::Object:
    case Kind::Call:
      if (v.kind == Kind::Object) out += "new ";
      render(p, v.callable, 0, out);
      if (v.args != kNoRef && v.args < p.values.size()) list(p.values[v.args].items, "(", ")", false);
      break;
  }
}

}  // namespace

const Value& Pickle::at(Ref r) const {
  GRASP_CHECK(r < values.size(), source, ": pickle value ", r, " does not exist (", values.size(), " values)");
  return values[r];
}

bool Pickle::is_str(Ref r, std::string_view s) const {
  return r < values.size() && values[r].kind == Kind::Str && values[r].text == s;
}

Ref Pickle::dict_get(Ref dict, std::string_view key) const {
  const Value& d = at(dict);
  if (d.kind != Kind::Dict) return kNoRef;
  for (size_t i = d.items.size(); i >= 2; i -= 2)
    if (is_str(d.items[i - 2], key)) return d.items[i - 1];
  return kNoRef;
}

Pickle parse(const uint8_t* data, size_t size, const std::string& source, size_t base_offset) {
  return Machine(data, size, source, base_offset).run();
}

bool is_utf8(std::string_view s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = p[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    size_t len;
    unsigned char lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
    if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c == 0xE0) len = 3, lo = 0xA0;
    else if (c == 0xED) len = 3, hi = 0x9F;  // no surrogates
    else if (c >= 0xE1 && c <= 0xEF) len = 3;
    else if (c == 0xF0) len = 4, lo = 0x90;
    else if (c >= 0xF1 && c <= 0xF3) len = 4;
    else if (c == 0xF4) len = 4, hi = 0x8F;
    else return false;
    if (n - i < len || p[i + 1] < lo || p[i + 1] > hi) return false;
    for (size_t k = 2; k < len; ++k)
      if (p[i + k] < 0x80 || p[i + k] > 0xBF) return false;
    i += len;
  }
  return true;
}

const char* opcode_name(uint8_t op) {
  for (const auto& o : kOpcodes)
    if (o.code == op) return o.name;
  return nullptr;
}

const char* kind_name(Kind kind) {
  switch (kind) {
    case Kind::None: return "none";
    case Kind::Bool: return "bool";
    case Kind::Int: return "int";
    case Kind::BigInt: return "int";
    case Kind::Float: return "float";
    case Kind::Str: return "str";
    case Kind::Bytes: return "bytes";
    case Kind::Tuple: return "tuple";
    case Kind::List: return "list";
    case Kind::Dict: return "dict";
    case Kind::Set: return "set";
    case Kind::Global: return "global";
    case Kind::Object: return "object";
    case Kind::Call: return "call";
    case Kind::PersistentId: return "persistent id";
  }
  return "?";
}

std::string repr(const Pickle& p, Ref r, int depth) {
  std::string out;
  render(p, r, depth, out);
  return out;
}

}  // namespace grasp::pickle
