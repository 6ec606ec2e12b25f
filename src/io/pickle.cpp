// Pickle reader for PyTables attributes (see pickle.hpp). A stack machine over the opcodes;
// memo references to containers are deep copies, so no value can contain itself (no cycles,
// no leaks), and the number of values built and their nesting are capped.
#include "io/pickle.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <map>

#include "quadmotion/error.hpp"

namespace quadmotion::io::detail {

namespace {

using Ptr = std::shared_ptr<PyValue>;
constexpr size_t kMaxValues = 1u << 20;  // values built, copies included
constexpr int kMaxDepth = 64;            // nesting of containers

class Unpickler {
 public:
  Unpickler(std::string_view in, const std::string& what) : in_(in), what_(what) {}

  Ptr run() {
    while (pos_ < in_.size()) {
      const size_t at = pos_;
      const auto op = static_cast<unsigned char>(in_[pos_++]);
      if (op == '.') {
        if (stack_.empty() || is_mark(stack_.back())) fail(at, "STOP with an empty stack");
        return stack_.back();
      }
      step(op, at);
    }
    fail(pos_, "expected the STOP opcode '.', found the end of the data");
  }

 private:
  [[noreturn]] void fail(size_t at, const std::string& what) const {
    throw FormatError(what_, "pickle byte " + std::to_string(at), what);
  }

  Ptr make(PyValue::Kind k) {
    if (++built_ > kMaxValues) fail(pos_, "more than " + std::to_string(kMaxValues) + " values");
    auto v = std::make_shared<PyValue>();
    v->kind = k;
    return v;
  }
  Ptr str(std::string s) {
    Ptr v = make(PyValue::Kind::kStr);
    v->s = std::move(s);
    return v;
  }
  Ptr integer(int64_t i, PyValue::Kind k = PyValue::Kind::kInt) {
    Ptr v = make(k);
    v->i = i;
    return v;
  }

  // The mark is a sentinel pointer that never escapes the stack.
  bool is_mark(const Ptr& p) const { return p == mark_; }

  Ptr pop(size_t at) {
    if (stack_.empty() || is_mark(stack_.back())) fail(at, "stack underflow");
    Ptr v = stack_.back();
    stack_.pop_back();
    return v;
  }
  // Items above the topmost mark (removed together with the mark).
  std::vector<Ptr> pop_to_mark(size_t at) {
    size_t m = stack_.size();
    while (m > 0 && !is_mark(stack_[m - 1])) --m;
    if (m == 0) fail(at, "no MARK on the stack");
    std::vector<Ptr> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m - 1);
    return items;
  }

  int depth_of(const Ptr& v) const {
    auto it = depth_.find(v.get());
    return it == depth_.end() ? 0 : it->second;
  }
  void add_items(size_t at, const Ptr& container, const std::vector<Ptr>& items) {
    int d = depth_of(container);
    for (const auto& c : items) d = std::max(d, depth_of(c) + 1);
    if (d > kMaxDepth) fail(at, "containers nested deeper than " + std::to_string(kMaxDepth));
    depth_[container.get()] = d;
    container->items.insert(container->items.end(), items.begin(), items.end());
  }
  Ptr container(size_t at, PyValue::Kind k, const std::vector<Ptr>& items) {
    Ptr v = make(k);
    add_items(at, v, items);
    return v;
  }
  Ptr deep_copy(const Ptr& v) {
    if (v->items.empty()) {
      Ptr c = make(v->kind);
      c->i = v->i, c->f = v->f, c->s = v->s;
      return c;
    }
    Ptr c = make(v->kind);
    for (const auto& it : v->items) c->items.push_back(deep_copy(it));
    depth_[c.get()] = depth_of(v);
    return c;
  }
  Ptr target(size_t at, PyValue::Kind k1, PyValue::Kind k2, const char* op) {
    if (stack_.empty() || is_mark(stack_.back()) || (stack_.back()->kind != k1 && stack_.back()->kind != k2))
      fail(at, std::string(op) + " needs a " + (k1 == PyValue::Kind::kList ? "list" : "dict") +
                   " below its argument");
    return stack_.back();
  }

  std::string_view line(size_t at) {
    const size_t e = in_.find('\n', pos_);
    if (e == std::string_view::npos) fail(at, "expected a newline-terminated argument");
    std::string_view l = in_.substr(pos_, e - pos_);
    pos_ = e + 1;
    return l;
  }
  std::string_view bytes(size_t n, size_t at) {
    if (n > in_.size() - pos_) fail(at, "argument of " + std::to_string(n) + " bytes runs past the end");
    std::string_view b = in_.substr(pos_, n);
    pos_ += n;
    return b;
  }
  uint64_t le(size_t n, size_t at) {
    const std::string_view b = bytes(n, at);
    uint64_t v = 0;
    for (size_t k = 0; k < n; ++k) v |= static_cast<uint64_t>(static_cast<unsigned char>(b[k])) << (8 * k);
    return v;
  }
  int64_t parse_int(std::string_view s, size_t at) {
    if (!s.empty() && s.back() == 'L') s.remove_suffix(1);
    int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size())
      fail(at, "expected an integer, found '" + std::string(s.substr(0, 40)) + "'");
    return v;
  }

  static void append_utf8(std::string* out, uint32_t cp) {
    if (cp < 0x80) {
      out->push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      out->push_back(static_cast<char>(0xc0 | (cp >> 6)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
    } else if (cp < 0x10000) {
      out->push_back(static_cast<char>(0xe0 | (cp >> 12)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3f)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
    } else {
      out->push_back(static_cast<char>(0xf0 | (cp >> 18)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3f)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3f)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
    }
  }
  // raw-unicode-escape: \uXXXX and \UXXXXXXXX escapes, every other byte is Latin-1.
  std::string raw_unicode(std::string_view s, size_t at) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
      const auto c = static_cast<unsigned char>(s[i]);
      if (c == '\\' && i + 1 < s.size() && (s[i + 1] == 'u' || s[i + 1] == 'U')) {
        const size_t n = s[i + 1] == 'u' ? 4 : 8;
        if (i + 2 + n > s.size()) fail(at, "cut-short \\u escape");
        uint32_t cp = 0;
        const auto r = std::from_chars(s.data() + i + 2, s.data() + i + 2 + n, cp, 16);
        if (r.ec != std::errc() || r.ptr != s.data() + i + 2 + n || cp > 0x10ffff) fail(at, "bad \\u escape");
        append_utf8(&out, cp);
        i += 1 + n;
      } else {
        append_utf8(&out, c);
      }
    }
    return out;
  }
  // STRING argument: a Python repr, 'text' or "text", with backslash escapes.
  std::string repr_string(std::string_view s, size_t at) {
    if (s.size() < 2 || (s.front() != '\'' && s.front() != '"') || s.back() != s.front())
      fail(at, "expected a quoted string");
    s = s.substr(1, s.size() - 2);
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
      if (s[i] != '\\' || i + 1 == s.size()) {
        out.push_back(s[i]);
        continue;
      }
      const char e = s[++i];
      switch (e) {
        case 'n':
          out.push_back('\n');
          break;
        case 't':
          out.push_back('\t');
          break;
        case 'r':
          out.push_back('\r');
          break;
        case '\\':
          out.push_back('\\');
          break;
        case '\'':
          out.push_back('\'');
          break;
        case '"':
          out.push_back('"');
          break;
        case 'x': {
          unsigned v = 0;
          if (i + 2 >= s.size()) fail(at, "cut-short \\x escape");
          const auto r = std::from_chars(s.data() + i + 1, s.data() + i + 3, v, 16);
          if (r.ec != std::errc() || r.ptr != s.data() + i + 3) fail(at, "bad \\x escape");
          out.push_back(static_cast<char>(v));
          i += 2;
          break;
        }
        default:
          out.push_back('\\'), out.push_back(e);
      }
    }
    return out;
  }

  void put(uint64_t key, size_t at) {
    if (stack_.empty() || is_mark(stack_.back())) fail(at, "PUT with an empty stack");
    if (memo_.size() > kMaxValues) fail(at, "too many memo entries");
    memo_[key] = stack_.back();
  }
  void get(uint64_t key, size_t at) {
    auto it = memo_.find(key);
    if (it == memo_.end()) fail(at, "memo entry " + std::to_string(key) + " was never stored");
    stack_.push_back(deep_copy(it->second));
  }

  // Over 80 lines: one case per pickle opcode (protocols 0-5), as pickletools lists them.
  void step(unsigned op, size_t at) {
    using K = PyValue::Kind;
    switch (op) {
      case '(':
        stack_.push_back(mark_);
        return;
      case 'N':
        stack_.push_back(make(K::kNone));
        return;
      case 0x88:
        stack_.push_back(integer(1, K::kBool));
        return;
      case 0x89:
        stack_.push_back(integer(0, K::kBool));
        return;
      case 'I': {
        const std::string_view l = line(at);
        if (l == "01" || l == "00") return stack_.push_back(integer(l == "01", K::kBool));
        return stack_.push_back(integer(parse_int(l, at)));
      }
      case 'L':
        return stack_.push_back(integer(parse_int(line(at), at)));
      case 'J':
        return stack_.push_back(integer(static_cast<int32_t>(le(4, at))));
      case 'K':
        return stack_.push_back(integer(static_cast<int64_t>(le(1, at))));
      case 'M':
        return stack_.push_back(integer(static_cast<int64_t>(le(2, at))));
      case 0x8a: {  // LONG1: little-endian two's complement of n bytes
        const size_t n = le(1, at);
        if (n > 8) fail(at, "integer wider than 64 bits");
        uint64_t v = le(n, at);
        if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1) v |= ~uint64_t{0} << (8 * n);
        return stack_.push_back(integer(static_cast<int64_t>(v)));
      }
      case 'F': {
        const std::string_view l = line(at);
        double v = 0;
        const auto r = std::from_chars(l.data(), l.data() + l.size(), v);
        if (r.ec != std::errc() || r.ptr != l.data() + l.size()) fail(at, "expected a float");
        Ptr p = make(K::kFloat);
        p->f = v;
        return stack_.push_back(p);
      }
      case 'G': {
        const std::string_view b = bytes(8, at);
        uint64_t bits = 0;
        for (int k = 0; k < 8; ++k) bits = bits << 8 | static_cast<unsigned char>(b[static_cast<size_t>(k)]);
        double v;
        std::memcpy(&v, &bits, 8);
        Ptr p = make(K::kFloat);
        p->f = v;
        return stack_.push_back(p);
      }
      case 'S':
        return stack_.push_back(str(repr_string(line(at), at)));
      case 'V':
        return stack_.push_back(str(raw_unicode(line(at), at)));
      case 'X':
      case 'T':
      case 'B':
        return stack_.push_back(str(std::string(bytes(le(4, at), at))));
      case 'U':
      case 'C':
      case 0x8c:
        return stack_.push_back(str(std::string(bytes(le(1, at), at))));
      case 0x8d:
      case 0x8e:
        return stack_.push_back(str(std::string(bytes(le(8, at), at))));
      case ']':
        return stack_.push_back(make(K::kList));
      case ')':
        return stack_.push_back(make(K::kTuple));
      case '}':
        return stack_.push_back(make(K::kDict));
      case 'l':
        return stack_.push_back(container(at, K::kList, pop_to_mark(at)));
      case 't':
        return stack_.push_back(container(at, K::kTuple, pop_to_mark(at)));
      case 'd': {
        auto items = pop_to_mark(at);
        if (items.size() % 2) fail(at, "DICT with an odd number of items");
        return stack_.push_back(container(at, K::kDict, items));
      }
      case 0x85:
      case 0x86:
      case 0x87: {
        std::vector<Ptr> items(op - 0x84);
        for (size_t k = items.size(); k-- > 0;) items[k] = pop(at);
        return stack_.push_back(container(at, K::kTuple, items));
      }
      case 'a': {
        Ptr v = pop(at);
        Ptr list = target(at, K::kList, K::kList, "APPEND");
        return add_items(at, list, {v});
      }
      case 'e': {
        auto items = pop_to_mark(at);
        Ptr list = target(at, K::kList, K::kList, "APPENDS");
        return add_items(at, list, items);
      }
      case 's': {
        Ptr v = pop(at), k = pop(at);
        Ptr dict = target(at, K::kDict, K::kDict, "SETITEM");
        return add_items(at, dict, {k, v});
      }
      case 'u': {
        auto items = pop_to_mark(at);
        if (items.size() % 2) fail(at, "SETITEMS with an odd number of items");
        Ptr dict = target(at, K::kDict, K::kDict, "SETITEMS");
        return add_items(at, dict, items);
      }
      case 'p':
        return put(static_cast<uint64_t>(parse_int(line(at), at)), at);
      case 'q':
        return put(le(1, at), at);
      case 'r':
        return put(le(4, at), at);
      case 0x94:
        return put(memo_.size(), at);
      case 'g':
        return get(static_cast<uint64_t>(parse_int(line(at), at)), at);
      case 'h':
        return get(le(1, at), at);
      case 'j':
        return get(le(4, at), at);
      case '0':
        pop(at);
        return;
      case '1':
        pop_to_mark(at);
        return;
      case '2': {
        Ptr v = pop(at);
        stack_.push_back(v);
        stack_.push_back(deep_copy(v));
        return;
      }
      case 0x80:
        le(1, at);
        return;  // PROTO
      case 0x95:
        le(8, at);
        return;  // FRAME
      default: {
        static const char* kDigits = "0123456789abcdef";
        fail(at, std::string("unsupported pickle opcode 0x") + kDigits[op >> 4] + kDigits[op & 15] +
                     " (only plain data: None, bool, int, float, str, list, tuple, dict)");
      }
    }
  }

  std::string_view in_;
  const std::string& what_;
  size_t pos_ = 0;
  size_t built_ = 0;
  Ptr mark_ = std::make_shared<PyValue>();
  std::vector<Ptr> stack_;
  std::map<uint64_t, Ptr> memo_;
  std::map<const PyValue*, int> depth_;
};

}  // namespace

std::shared_ptr<PyValue> unpickle(std::string_view bytes, const std::string& what) {
  return Unpickler(bytes, what).run();
}

}  // namespace quadmotion::io::detail
