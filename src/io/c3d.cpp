// C3D reader and writer (https://www.c3d.org, "The C3D File Format User Guide").
//
// A C3D file is a 512-byte header block, a parameter section of 512-byte blocks (groups and
// parameters such as POINT:LABELS) and a data section of frames, each frame holding the 3D
// points (X, Y, Z, residual word) followed by the analog samples of that frame. Numbers are
// in the byte order and float format of the processor named in the parameter section:
// Intel (little-endian IEEE), DEC (little-endian integers, VAX F floats) or MIPS (big-endian
// IEEE). Points are stored as int16 times POINT:SCALE when the scale is positive, as float32
// when it is negative.
//
// The reader takes the whole file as bytes and every access goes through bounds-checked
// helpers, so a damaged file gives a FormatError naming the byte offset and never a read
// out of bounds. Every loop is bounded by the file size: parameter records only move forward
// and the frame count is capped by the whole frames the data section holds.
// docs/formats-c3d.md documents which header field or parameter wins when they disagree.
#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "io/formats_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::io {
namespace {

constexpr size_t kBlock = 512;
constexpr uint8_t kKey = 0x50;  // byte 1 of every C3D header
constexpr int kIntel = 84, kDec = 85, kMips = 86;
constexpr size_t kMaxLabelsShown = 5;  // duplicate labels listed in one warning

std::string byte_place(size_t offset) { return "byte " + std::to_string(offset); }

std::string hex_byte(unsigned v) {
  static const char* kDigits = "0123456789abcdef";
  return std::string("0x") + kDigits[(v >> 4) & 15] + kDigits[v & 15];
}

// Converts a VAX F float (as stored by DEC processors) to IEEE. VAX F keeps the 16-bit halves
// swapped relative to IEEE little-endian and has an exponent bias of 128 with the hidden bit
// at 0.5, so after swapping the halves the value is the IEEE value divided by 4.
float dec_to_float(const uint8_t* b) {
  const uint32_t bits = static_cast<uint32_t>(b[2]) | static_cast<uint32_t>(b[3]) << 8 |
                        static_cast<uint32_t>(b[0]) << 16 | static_cast<uint32_t>(b[1]) << 24;
  if ((bits & 0x7f800000u) == 0) return 0.0f;  // exponent 0: zero (or a reserved operand)
  return std::bit_cast<float>(bits) / 4.0f;
}

// Bounds-checked view of the file bytes in one processor's number format.
class Bytes {
 public:
  Bytes(std::span<const std::byte> data, const std::string& file) : data_(data), file_(file) {}

  size_t size() const { return data_.size(); }
  const std::string& file() const { return file_; }
  void set_processor(int p) { proc_ = p; }
  int processor() const { return proc_; }

  // Throws unless [offset, offset + n) lies in the file.
  void require(size_t offset, size_t n, const char* what) const {
    if (offset > data_.size() || n > data_.size() - offset)
      throw FormatError(file_, byte_place(offset),
                        std::string("expected ") + what + " (" + std::to_string(n) +
                            " bytes), found end of file at byte " + std::to_string(data_.size()));
  }
  const uint8_t* ptr(size_t offset) const { return reinterpret_cast<const uint8_t*>(data_.data()) + offset; }

  uint8_t u8(size_t o, const char* what = "a byte") const {
    require(o, 1, what);
    return *ptr(o);
  }
  int8_t i8(size_t o, const char* what = "a byte") const { return static_cast<int8_t>(u8(o, what)); }
  uint16_t u16(size_t o, const char* what = "a 16-bit word") const {
    require(o, 2, what);
    return u16_unchecked(ptr(o));
  }
  int16_t i16(size_t o, const char* what = "a 16-bit word") const {
    return static_cast<int16_t>(u16(o, what));
  }
  float f32(size_t o, const char* what = "a 32-bit float") const {
    require(o, 4, what);
    return f32_unchecked(ptr(o));
  }

  uint16_t u16_unchecked(const uint8_t* p) const {
    return proc_ == kMips ? static_cast<uint16_t>(p[0] << 8 | p[1]) : static_cast<uint16_t>(p[1] << 8 | p[0]);
  }
  float f32_unchecked(const uint8_t* p) const {
    if (proc_ == kDec) return dec_to_float(p);
    uint32_t bits;
    if (proc_ == kMips)
      bits = static_cast<uint32_t>(p[0]) << 24 | static_cast<uint32_t>(p[1]) << 16 |
             static_cast<uint32_t>(p[2]) << 8 | p[3];
    else
      bits = static_cast<uint32_t>(p[3]) << 24 | static_cast<uint32_t>(p[2]) << 16 |
             static_cast<uint32_t>(p[1]) << 8 | p[0];
    return std::bit_cast<float>(bits);
  }

 private:
  std::span<const std::byte> data_;
  const std::string& file_;
  int proc_ = kIntel;
};

// One parameter record: type (-1 char, 1 byte, 2 int16, 4 float), dimensions and where its
// data lies in the file (already checked to lie inside it).
struct Param {
  int type = 0;
  std::vector<int> dims;
  size_t offset = 0;  // byte offset of the data
  size_t count = 0;   // number of elements (product of dims, 1 for a scalar)
  size_t record = 0;  // byte offset of the record, for messages
};

struct Parameters {
  std::map<std::string, Param> by_name;  // "GROUP:NAME", upper case

  const Param* find(const std::string& key) const {
    auto it = by_name.find(key);
    return it == by_name.end() ? nullptr : &it->second;
  }
};

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  auto blank = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
  while (b < e && blank(s[b])) ++b;
  while (e > b && blank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

bool valid_utf8(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const size_t n = c < 0x80 ? 0 : (c >> 5) == 6 ? 1 : (c >> 4) == 14 ? 2 : (c >> 3) == 30 ? 3 : 4;
    if (n == 4 || i + n >= s.size()) return false;  // bad lead byte or cut-short sequence
    for (size_t k = 1; k <= n; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 2) return false;
    i += n + 1;
  }
  return true;
}

// Labels are plain bytes in the file; old files use Latin-1, new ones UTF-8. Control bytes
// become '_' so that names print on one line and serialise to JSON.
std::string clean_text(const std::string& raw) {
  std::string s = trim(raw);
  for (char& c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) c = '_';
  }
  if (valid_utf8(s)) return s;
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x80) {
      out += c;
    } else {
      out += static_cast<char>(0xc0 | (u >> 6));
      out += static_cast<char>(0x80 | (u & 0x3f));
    }
  }
  return out;
}

// Reads the group/parameter records from `start` (first record, after the 4-byte section
// header) up to `end`. Records only move forward (the next-record offset must be positive),
// so the loop ends within (end - start) / 4 steps. A record whose data would run past `end`
// is skipped with a warning: only the few parameters read_c3d needs matter, and the header
// gives fallbacks for most of them.
Parameters parse_parameters(const Bytes& in, size_t start, size_t end, Warnings* warnings) {
  Parameters params;
  std::map<int, std::string> groups;
  struct Pending {
    int group;
    std::string name;
    Param p;
  };
  std::vector<Pending> pending;
  size_t o = start;
  bool warned_skip = false;
  while (o + 2 <= end) {
    const int name_len = std::abs(static_cast<int>(in.i8(o)));
    const int id = in.i8(o + 1);
    if (name_len == 0) break;  // end of the section
    const size_t name_at = o + 2;
    const size_t next_at = name_at + name_len;  // the 16-bit offset to the next record
    if (next_at + 2 > end) break;
    std::string name(reinterpret_cast<const char*>(in.ptr(name_at)), name_len);
    name = upper(trim(name));
    const int next = in.i16(next_at);
    if (id < 0) {
      groups[-id] = name;
    } else if (id > 0) {
      // type, number of dimensions, dimensions, data
      Param p;
      p.record = o;
      bool ok = next_at + 4 <= end;
      if (ok) {
        p.type = in.i8(next_at + 2);
        const int ndims = in.u8(next_at + 3);
        ok = next_at + 4 + ndims <= end && (p.type == -1 || p.type == 1 || p.type == 2 || p.type == 4);
        if (ok) {
          size_t count = 1;
          for (int d = 0; d < ndims && ok; ++d) {
            const int dim = in.u8(next_at + 4 + d);
            p.dims.push_back(dim);
            count *= static_cast<size_t>(dim);
            ok = count <= end;  // no parameter is larger than the file
          }
          p.offset = next_at + 4 + ndims;
          p.count = count;
          const size_t bytes = count * static_cast<size_t>(std::abs(p.type));
          ok = ok && p.offset <= end && bytes <= end - p.offset;
        }
      }
      if (ok) {
        pending.push_back({id, name, p});
      } else if (warnings && !warned_skip) {
        warned_skip = true;
        warnings->push_back(in.file() + ": " + byte_place(o) + ": parameter " + name + " of group " +
                            std::to_string(id) +
                            " has a bad type or runs past the parameter section; ignored");
      }
    }
    if (next <= 0) break;  // last record
    o = next_at + static_cast<size_t>(next);
  }
  for (auto& e : pending) {
    auto g = groups.find(e.group);
    if (g == groups.end()) continue;
    params.by_name.emplace(g->second + ":" + e.name, e.p);
  }
  return params;
}

// Numeric values of a parameter (byte, int16 or float) as doubles; int16 values are read
// as signed unless `unsigned16` (counts and block numbers are unsigned in practice).
std::vector<double> numbers(const Bytes& in, const Param* p, bool unsigned16 = false) {
  std::vector<double> v;
  if (!p || p->type == -1) return v;
  v.reserve(p->count);
  for (size_t i = 0; i < p->count; ++i) {
    if (p->type == 1)
      v.push_back(in.u8(p->offset + i));
    else if (p->type == 2)
      v.push_back(unsigned16 ? in.u16(p->offset + 2 * i) : in.i16(p->offset + 2 * i));
    else
      v.push_back(in.f32(p->offset + 4 * i));
  }
  return v;
}

std::optional<double> first_number(const Bytes& in, const Param* p, bool unsigned16 = false) {
  if (!p || p->type == -1 || p->count == 0) return std::nullopt;
  const double v = numbers(in, p, unsigned16).front();
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

// Strings of a char parameter: dims [length, count...] give count strings of `length`
// bytes; one dimension is one string; a scalar is one character.
std::vector<std::string> strings(const Bytes& in, const Param* p) {
  std::vector<std::string> out;
  if (!p || p->type != -1) return out;
  const size_t len = p->dims.empty() ? 1 : static_cast<size_t>(p->dims[0]);
  if (len == 0) return out;
  const size_t n = p->count / len;
  out.reserve(n);
  for (size_t i = 0; i < n; ++i)
    out.emplace_back(reinterpret_cast<const char*>(in.ptr(p->offset + i * len)), len);
  return out;
}

// Millimetres per unit of POINT:UNITS, or 0 when the name is unknown.
double unit_to_mm(const std::string& units) {
  std::string u;
  for (char c : units) u += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (u == "mm" || u.rfind("milli", 0) == 0) return 1.0;
  if (u == "cm" || u.rfind("centi", 0) == 0) return 10.0;
  if (u == "dm" || u.rfind("deci", 0) == 0) return 100.0;
  if (u == "m" || u.rfind("met", 0) == 0) return 1000.0;  // "meters", "metres", "mete" (cut)
  if (u == "in" || u == "inch" || u == "inches" || u == "\"") return 25.4;
  if (u == "ft" || u == "feet" || u == "foot") return 304.8;
  return 0.0;
}

// Everything read_c3d needs from the header and parameter section.
struct Layout {
  C3dInfo info;
  size_t frame_bytes = 0;
  size_t point_bytes = 0;
  // Analog decoding: value = (raw - offset[c]) * scale[c] * gen_scale, `per_point` samples
  // of every channel per 3D frame (0: no analog data read).
  int analog_per_point = 0;
  bool analog_unsigned = false;
  std::vector<double> analog_scale, analog_offset;
  double analog_gen_scale = 1.0;
};

// Strings of PARAM, PARAM2, PARAM3, ... (the convention for more than 255 labels), cleaned,
// the first `n` of them (padded with empty strings).
std::vector<std::string> string_list(const Bytes& in, const Parameters& P, const std::string& key, size_t n) {
  std::vector<std::string> raw = strings(in, P.find(key));
  for (int k = 2; raw.size() < n && k < 1000; ++k) {
    const Param* more = P.find(key + std::to_string(k));
    if (!more) break;
    for (auto& s : strings(in, more)) raw.push_back(std::move(s));
  }
  raw.resize(n);
  for (auto& s : raw) s = clean_text(s);
  return raw;
}

// Names made unique with _2, _3, ... suffixes; blank names become <prefix><number>. Returns
// the renamings ("old -> new") for a warning.
std::vector<std::string> make_unique_names(std::vector<std::string>* names, const std::string& prefix) {
  std::unordered_set<std::string> taken;
  taken.reserve(names->size() * 2);
  std::unordered_map<std::string, int> next_suffix;
  std::vector<std::string> renamed;
  for (size_t i = 0; i < names->size(); ++i) {
    std::string name = (*names)[i];
    if (name.empty()) name = prefix + std::to_string(i + 1);
    if (taken.count(name)) {
      int& k = next_suffix[name];
      if (k < 2) k = 2;
      std::string unique;
      do unique = name + "_" + std::to_string(k++);
      while (taken.count(unique));
      renamed.push_back(name + " -> " + unique);
      name = unique;
    }
    taken.insert(name);
    (*names)[i] = std::move(name);
  }
  return renamed;
}

std::string renamed_list(const std::vector<std::string>& renamed) {
  std::string list;
  for (size_t i = 0; i < renamed.size() && i < kMaxLabelsShown; ++i) list += (i ? ", " : "") + renamed[i];
  if (renamed.size() > kMaxLabelsShown) list += ", ...";
  return list;
}

// ANALOG group: channel names, units, scales and how many samples each frame holds. A layout
// the data cannot be decoded by (samples per frame not a multiple of the channels) is skipped
// with a warning; the points still read.
void parse_analog(const Bytes& in, const Parameters& P, Layout* L,
                  const std::function<void(const std::string&)>& warn) {
  C3dInfo& info = L->info;
  const int channels = info.analog_channels, per_frame = info.analog_per_frame;
  if (per_frame <= 0) return;
  if (channels <= 0) {
    warn("the data hold " + std::to_string(per_frame) + " analog samples per frame but ANALOG:USED is " +
         std::to_string(channels) + "; analog data ignored");
    return;
  }
  if (per_frame % channels != 0) {
    warn("analog samples per frame (" + std::to_string(per_frame) + ") are not a multiple of ANALOG:USED (" +
         std::to_string(channels) + "); analog data ignored");
    return;
  }
  L->analog_per_point = per_frame / channels;
  AnalogData& a = info.analog;
  a.rate = info.rate * L->analog_per_point;
  if (info.analog_rate > 0 && std::abs(info.analog_rate - a.rate) > 1e-3 * a.rate)
    warn("ANALOG:RATE is " + std::to_string(info.analog_rate) + " Hz but the data hold " +
         std::to_string(L->analog_per_point) + " samples per frame at " + std::to_string(info.rate) +
         " Hz; using " + std::to_string(a.rate) + " Hz");
  const auto n = static_cast<size_t>(channels);
  a.names = string_list(in, P, "ANALOG:LABELS", n);
  const auto renamed = make_unique_names(&a.names, "A");
  if (!renamed.empty())
    warn(std::to_string(renamed.size()) + " duplicate analog labels made unique: " + renamed_list(renamed));
  a.units = string_list(in, P, "ANALOG:UNITS", n);
  a.descriptions = string_list(in, P, "ANALOG:DESCRIPTIONS", n);
  L->analog_scale = numbers(in, P.find("ANALOG:SCALE"));
  L->analog_scale.resize(n, 1.0);
  L->analog_offset = numbers(in, P.find("ANALOG:OFFSET"));
  L->analog_offset.resize(n, 0.0);
  for (auto& v : L->analog_scale)
    if (!std::isfinite(v)) v = 1.0;
  for (auto& v : L->analog_offset)
    if (!std::isfinite(v)) v = 0.0;
  if (auto g = first_number(in, P.find("ANALOG:GEN_SCALE")); g && *g != 0.0) L->analog_gen_scale = *g;
  const auto format = strings(in, P.find("ANALOG:FORMAT"));
  L->analog_unsigned = !format.empty() && upper(trim(format.front())) == "UNSIGNED";
  if (L->analog_unsigned) {  // offsets of unsigned data are unsigned words too
    L->analog_offset = numbers(in, P.find("ANALOG:OFFSET"), true);
    L->analog_offset.resize(n, 0.0);
  }

  // Force platforms: their channels, corners and origin (in the point unit, here to mm).
  const auto used = first_number(in, P.find("FORCE_PLATFORM:USED"), true);
  if (!used || *used <= 0) return;
  const auto count = static_cast<size_t>(std::min(*used, 1000.0));
  const auto types = numbers(in, P.find("FORCE_PLATFORM:TYPE"));
  const Param* ch = P.find("FORCE_PLATFORM:CHANNEL");
  const auto chans = numbers(in, ch);
  const size_t per =
      ch && ch->dims.size() >= 2 ? static_cast<size_t>(ch->dims[0]) : (count ? chans.size() / count : 0);
  const auto corners = numbers(in, P.find("FORCE_PLATFORM:CORNERS"));
  const auto origin = numbers(in, P.find("FORCE_PLATFORM:ORIGIN"));
  for (size_t k = 0; k < count; ++k) {
    ForcePlatform fp;
    fp.type = k < types.size() && std::isfinite(types[k]) ? static_cast<int>(types[k]) : 0;
    for (size_t c = 0; c < per && k * per + c < chans.size(); ++c)
      fp.channels.push_back(static_cast<int>(chans[k * per + c]));
    for (size_t c = 0; c < 12; ++c)
      if (k * 12 + c < corners.size()) fp.corners[c] = static_cast<float>(corners[k * 12 + c] * info.unit_mm);
    for (size_t c = 0; c < 3; ++c)
      if (k * 3 + c < origin.size()) fp.origin[c] = static_cast<float>(origin[k * 3 + c] * info.unit_mm);
    a.platforms.push_back(std::move(fp));
  }
}

// Events: the EVENT group (ezc3d/BTK layout: USED, TIMES as (minutes, seconds) pairs, LABELS,
// CONTEXTS, DESCRIPTIONS, SUBJECTS), else the header's event block (words 150-234: up to 18
// times in seconds and 4-character labels).
std::vector<MotionEvent> parse_events(const Bytes& in, const Parameters& P,
                                      const std::function<void(const std::string&)>& warn) {
  std::vector<MotionEvent> out;
  const auto used = first_number(in, P.find("EVENT:USED"), true);
  if (used && *used > 0) {
    const Param* tp = P.find("EVENT:TIMES");
    const auto times = numbers(in, tp);
    size_t n = static_cast<size_t>(*used);
    if (times.size() / 2 < n) {
      warn("EVENT:USED is " + std::to_string(n) + " but EVENT:TIMES holds " +
           std::to_string(times.size() / 2) + " times; reading those");
      n = times.size() / 2;
    }
    const auto labels = string_list(in, P, "EVENT:LABELS", n);
    const auto contexts = string_list(in, P, "EVENT:CONTEXTS", n);
    const auto descriptions = string_list(in, P, "EVENT:DESCRIPTIONS", n);
    const auto subjects = string_list(in, P, "EVENT:SUBJECTS", n);
    for (size_t i = 0; i < n; ++i) {
      const double t = times[2 * i] * 60.0 + times[2 * i + 1];
      if (!std::isfinite(t)) {
        warn("event " + std::to_string(i + 1) + " (" + labels[i] + ") has no finite time; skipped");
        continue;
      }
      out.push_back({labels[i], contexts[i], descriptions[i], subjects[i], t});
    }
    return out;
  }
  if (in.u16(298) != 12345) return out;  // header word 150: the event block's key
  const int n = std::min<int>(in.u16(300), 18);
  for (int i = 0; i < n; ++i) {
    const double t = in.f32(304 + 4 * static_cast<size_t>(i));
    if (!std::isfinite(t)) continue;
    std::string label(reinterpret_cast<const char*>(in.ptr(396 + 4 * static_cast<size_t>(i))), 4);
    out.push_back({clean_text(label), "", "", "", t});
  }
  return out;
}

// The 512-byte header's words that the layout needs (the parameters may override them).
struct Header {
  size_t param_start = 0;
  int points = 0, analog = 0;
  int64_t first = 0, last = 0;
  float scale = 0, rate = 0;
  unsigned data_block = 0;
};

// Checks the key and the processor type, sets the byte order and reads the header words.
Header parse_header(Bytes& in, C3dInfo* info) {
  const std::string& file = in.file();
  if (in.size() < kBlock)
    throw FormatError(file, "byte 0",
                      "expected a 512-byte C3D header, found " + std::to_string(in.size()) + " bytes");
  const unsigned key = in.u8(1);
  if (key != kKey) throw FormatError(file, "byte 1", "expected the C3D key 0x50, found " + hex_byte(key));
  const unsigned param_block = in.u8(0);
  if (param_block < 2)
    throw FormatError(
        file, "byte 0",
        "expected a parameter section block number of at least 2, found " + std::to_string(param_block));
  Header h;
  h.param_start = (param_block - 1) * kBlock;
  in.require(h.param_start, 4, "the parameter section header");
  const int proc = in.u8(h.param_start + 3);
  if (proc != kIntel && proc != kDec && proc != kMips)
    throw FormatError(
        file, byte_place(h.param_start + 3),
        "expected processor type 84 (Intel), 85 (DEC) or 86 (MIPS), found " + std::to_string(proc));
  in.set_processor(proc);
  info->processor = proc == kIntel ? "intel" : proc == kDec ? "dec" : "mips";
  h.points = in.u16(2);
  h.analog = in.u16(4);
  h.first = in.u16(6);
  h.last = in.u16(8);
  h.scale = in.f32(12);
  h.data_block = in.u16(16);
  h.rate = in.f32(20);
  return h;
}

using Warn = std::function<void(const std::string&)>;

// Points (the header count lays out the data; POINT:USED should agree), the scale (its sign
// chooses integer or float storage) and the rate.
void parse_points(const Bytes& in, const Parameters& P, const Header& h, C3dInfo* info, const Warn& warn) {
  const std::string& file = in.file();
  info->points = h.points;
  if (auto used = first_number(in, P.find("POINT:USED"), true); used && static_cast<int>(*used) != h.points)
    warn("POINT:USED is " + std::to_string(static_cast<int>(*used)) + " but the header (byte 2) says " +
         std::to_string(h.points) + "; using the header");

  // Scale: POINT:SCALE, else the header.
  double scale = h.scale;
  if (auto s = first_number(in, P.find("POINT:SCALE")); s && *s != 0.0) {
    if (std::isfinite(h.scale) && h.scale != 0.0f && (*s < 0) != (h.scale < 0))
      warn("POINT:SCALE and the header scale (byte 12) differ in sign; using POINT:SCALE");
    scale = *s;
  }
  if (!std::isfinite(scale) || scale == 0.0) {
    if (info->points > 0)
      throw FormatError(file, "byte 12",
                        "expected a non-zero POINT:SCALE or header scale, found " + std::to_string(scale));
    scale = -1.0;
  }
  info->scale = scale;
  info->float_storage = scale < 0;

  // Rate: POINT:RATE, else the header.
  double rate = h.rate;
  if (auto r = first_number(in, P.find("POINT:RATE")); r && *r > 0) rate = *r;
  if (!std::isfinite(rate) || !(rate > 0) || rate > 1e7)
    throw FormatError(
        file, "byte 20",
        "expected a positive frame rate in POINT:RATE or the header, found " + std::to_string(rate));
  info->rate = rate;
}

// Analog samples per frame: header word 3 (channels x samples per point frame). When that
// overflowed 16 bits the parameters give it.
void parse_analog_counts(const Bytes& in, const Parameters& P, const Header& h, C3dInfo* info,
                         const Warn& warn) {
  info->analog_per_frame = h.analog;
  const auto analog_used = first_number(in, P.find("ANALOG:USED"), true);
  const auto analog_rate = first_number(in, P.find("ANALOG:RATE"));
  info->analog_channels = analog_used ? static_cast<int>(*analog_used) : 0;
  info->analog_rate = analog_rate && *analog_rate > 0 ? *analog_rate : 0.0;
  if (analog_used && analog_rate && *analog_rate > 0) {
    const double per = std::round(*analog_rate / info->rate);
    const double total = *analog_used * per;
    if (total > 65535 && total < 1e9 && static_cast<int64_t>(total) % 65536 == h.analog) {
      info->analog_per_frame = static_cast<int>(total);
      warn(
          "analog samples per frame overflow the header (byte 4); using ANALOG:USED x ANALOG:RATE / "
          "POINT:RATE = " +
          std::to_string(info->analog_per_frame));
    }
  }
}

void parse_units(const Bytes& in, const Parameters& P, C3dInfo* info, const Warn& warn) {
  info->unit_mm = 1.0;
  const auto units = strings(in, P.find("POINT:UNITS"));
  if (!units.empty()) info->units = clean_text(units.front());
  if (info->points > 0) {
    if (info->units.empty()) {
      warn("no POINT:UNITS; assuming mm");
    } else if (double f = unit_to_mm(info->units); f > 0) {
      info->unit_mm = f;
    } else {
      warn("unknown POINT:UNITS '" + info->units + "'; assuming mm");
    }
  }
}

// Data start: header word 9, else POINT:DATA_START.
void parse_data_start(const Bytes& in, const Parameters& P, const Header& h, C3dInfo* info) {
  unsigned data_block = h.data_block;
  if (data_block < 2) {
    if (auto d = first_number(in, P.find("POINT:DATA_START"), true)) data_block = static_cast<unsigned>(*d);
  }
  if (data_block < 2 || (data_block - 1) * kBlock > in.size())
    throw FormatError(in.file(), "byte 16",
                      "expected a data start block within the file (2.." +
                          std::to_string(in.size() / kBlock + 1) + "), found " + std::to_string(data_block));
  info->data_start = static_cast<int64_t>((data_block - 1) * kBlock);
}

// Frame layout and count: the header's first/last frame, POINT:FRAMES and TRIAL:ACTUAL_*
// (which hold counts past 16 bits), checked against the whole frames the data section holds.
void parse_frames(const Bytes& in, const Parameters& P, const Header& h, Layout* L, const Warn& warn) {
  C3dInfo& info = L->info;
  const size_t word = info.float_storage ? 4 : 2;
  L->point_bytes = static_cast<size_t>(info.points) * 4 * word;
  L->frame_bytes = L->point_bytes + static_cast<size_t>(info.analog_per_frame) * word;
  const size_t data_bytes = in.size() - static_cast<size_t>(info.data_start);
  const int64_t available = L->frame_bytes > 0 ? static_cast<int64_t>(data_bytes / L->frame_bytes) : 0;

  int64_t n = h.last >= h.first ? h.last - h.first + 1 : 0;
  info.first_frame = h.first;
  int64_t param_n = 0;
  if (const Param* f = P.find("POINT:FRAMES")) {
    if (auto v = first_number(in, f, true); v && *v >= 0 && *v < 1e12)
      param_n = static_cast<int64_t>(std::llround(*v));
  }
  int64_t trial_n = 0, trial_first = 0;
  {
    const auto s = numbers(in, P.find("TRIAL:ACTUAL_START_FIELD"), true);
    const auto e = numbers(in, P.find("TRIAL:ACTUAL_END_FIELD"), true);
    if (s.size() >= 2 && e.size() >= 2) {
      trial_first = static_cast<int64_t>(s[0]) + static_cast<int64_t>(s[1]) * 65536;
      const int64_t last = static_cast<int64_t>(e[0]) + static_cast<int64_t>(e[1]) * 65536;
      if (last >= trial_first) trial_n = last - trial_first + 1;
    }
  }
  if (trial_first > 65535 && trial_first % 65536 == h.first) info.first_frame = trial_first;
  for (int64_t c : {param_n, trial_n}) {
    if (c > n && (n == 0 || c > 65535 || h.last == 65535 || (c - n) % 65536 == 0)) n = c;
  }
  if (n > 0 && available > n && (available - n) % 65536 == 0) {
    warn("the frame count overflowed 16 bits in the header and parameters; using the data size (" +
         std::to_string(available) + " frames)");
    n = available;
  }
  if (n == 0 && available > 0 && info.points > 0) {
    warn("the header and parameters give no frame count; reading the " + std::to_string(available) +
         " whole frames of the data section");
    n = available;
  }
  info.frames_declared = n;
  info.frames = std::min(n, available);
  assert(info.frames >= 0 && info.frames <= available);
}

// `always_labels`: build the label list even when the data section holds no whole frame
// (read_c3d rejects such files, so it skips the work on damaged headers with 65535 points).
Layout parse_layout(Bytes& in, Warnings* warnings, bool always_labels) {
  const std::string& file = in.file();
  auto warn = [&](const std::string& w) {
    if (warnings) warnings->push_back(file + ": " + w);
  };
  Layout L;
  C3dInfo& info = L.info;
  const Header h = parse_header(in, &info);

  // The parameters end where the data begin (when the data follow them) or at the file end;
  // the block count in the section header is not trusted (parameterOverflow.c3d).
  size_t param_end = in.size();
  if (h.data_block >= 2 && (h.data_block - 1) * kBlock > h.param_start)
    param_end = std::min(param_end, (h.data_block - 1) * kBlock);
  const Parameters P = parse_parameters(in, h.param_start + 4, param_end, warnings);

  parse_points(in, P, h, &info, warn);
  parse_analog_counts(in, P, h, &info, warn);
  parse_units(in, P, &info, warn);
  parse_data_start(in, P, h, &info);
  parse_frames(in, P, h, &L, warn);
  if (info.frames == 0 && !always_labels) return L;

  // Labels: POINT:LABELS, LABELS2, LABELS3, ... in order, the first `points` of them.
  info.labels = string_list(in, P, "POINT:LABELS", static_cast<size_t>(info.points));
  const auto renamed = make_unique_names(&info.labels, "M");
  if (!renamed.empty())
    warn(std::to_string(renamed.size()) + " duplicate point labels made unique: " + renamed_list(renamed));
  parse_analog(in, P, &L, warn);
  info.analog_samples = L.analog_per_point > 0 ? info.frames * L.analog_per_point : 0;
  info.events = parse_events(in, P, warn);
  return L;
}

std::vector<std::byte> slurp(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw FormatError(path.string(), "", "cannot open the file for reading");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw FormatError(path.string(), "", "cannot determine the file size");
  f.seekg(0);
  std::vector<std::byte> bytes(static_cast<size_t>(size));
  if (size > 0 && !f.read(reinterpret_cast<char*>(bytes.data()), size))
    throw FormatError(path.string(), "", "cannot read the file");
  return bytes;
}

// ---- writer -----------------------------------------------------------------------------

class Writer {
 public:
  void u8(uint8_t v) { buf.push_back(static_cast<char>(v)); }
  void i8(int8_t v) { u8(static_cast<uint8_t>(v)); }
  void u16(uint16_t v) {
    u8(static_cast<uint8_t>(v & 0xff));
    u8(static_cast<uint8_t>(v >> 8));
  }
  void f32(float v) {
    const auto b = std::bit_cast<uint32_t>(v);
    for (int k = 0; k < 4; ++k) u8(static_cast<uint8_t>(b >> (8 * k)));
  }
  void text(const std::string& s) { buf += s; }
  void pad_to_block() { buf.resize((buf.size() + kBlock - 1) / kBlock * kBlock, '\0'); }
  void put_u16_at(size_t o, uint16_t v) {
    buf[o] = static_cast<char>(v & 0xff);
    buf[o + 1] = static_cast<char>(v >> 8);
  }
  std::string buf;
};

// One parameter or group record (Intel byte order).
struct Record {
  std::string name;
  int group = 0;  // group id (positive); records of a group definition have is_group
  bool is_group = false;
  int type = 0;
  std::vector<int> dims;
  std::string data;  // raw little-endian bytes
};

Record group_record(const std::string& name, int id) { return {name, id, true, 0, {}, {}}; }
Record int_param(const std::string& name, int group, uint16_t v) {
  Record r{name, group, false, 2, {}, {}};
  r.data = {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
  return r;
}
Record float_param(const std::string& name, int group, float v) {
  Record r{name, group, false, 4, {}, {}};
  const auto b = std::bit_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) r.data += static_cast<char>(b >> (8 * k));
  return r;
}
Record int_array_param(const std::string& name, int group, const std::vector<uint16_t>& v) {
  Record r{name, group, false, 2, {static_cast<int>(v.size())}, {}};
  for (auto x : v) r.data += std::string{static_cast<char>(x & 0xff), static_cast<char>(x >> 8)};
  return r;
}
Record string_param(const std::string& name, int group, const std::string& s) {
  return {name, group, false, -1, {static_cast<int>(s.size())}, s};
}
Record strings_param(const std::string& name, int group, const std::vector<std::string>& v, size_t len) {
  Record r{name, group, false, -1, {static_cast<int>(len), static_cast<int>(v.size())}, {}};
  for (const auto& s : v) r.data += s + std::string(len - s.size(), ' ');
  return r;
}

void write_record(Writer& w, const Record& r, bool last) {
  w.i8(static_cast<int8_t>(r.name.size()));
  w.i8(static_cast<int8_t>(r.is_group ? -r.group : r.group));
  w.text(r.name);
  // offset from the start of this field to the next record: itself (2), the rest, the
  // description length byte (1) and an empty description.
  const size_t rest = r.is_group ? 0 : 2 + r.dims.size() + r.data.size();
  w.u16(last ? 0 : static_cast<uint16_t>(2 + rest + 1));
  if (!r.is_group) {
    w.i8(static_cast<int8_t>(r.type));
    w.u8(static_cast<uint8_t>(r.dims.size()));
    for (int d : r.dims) w.u8(static_cast<uint8_t>(d));
    w.text(r.data);
  }
  w.u8(0);  // description length
}

// The analog samples of every frame (after the points of that frame), scaled to the
// channels' units. The caller has checked that the frames lie in the file.
void read_analog(const Bytes& in, const Layout& L, Motion* m) {
  const C3dInfo& info = L.info;
  if (L.analog_per_point <= 0) return;
  AnalogData& a = m->analog;
  a.rate = info.analog.rate;
  a.names = info.analog.names;
  a.units = info.analog.units;
  a.descriptions = info.analog.descriptions;
  a.platforms = info.analog.platforms;
  const size_t channels = a.names.size(), per = static_cast<size_t>(L.analog_per_point);
  a.num_samples = info.frames * L.analog_per_point;
  a.samples.resize(static_cast<size_t>(a.num_samples) * channels);
  std::vector<double> mul(channels);
  for (size_t c = 0; c < channels; ++c) mul[c] = L.analog_scale[c] * L.analog_gen_scale;
  float* out = a.samples.data();
  for (int64_t f = 0; f < info.frames; ++f) {
    const uint8_t* p =
        in.ptr(static_cast<size_t>(info.data_start) + static_cast<size_t>(f) * L.frame_bytes + L.point_bytes);
    for (size_t s = 0; s < per; ++s) {
      for (size_t c = 0; c < channels; ++c, ++out) {
        double raw;
        if (info.float_storage) {
          raw = in.f32_unchecked(p), p += 4;
        } else {
          const uint16_t w = in.u16_unchecked(p);
          raw = L.analog_unsigned ? static_cast<double>(w) : static_cast<double>(static_cast<int16_t>(w));
          p += 2;
        }
        const double v = (raw - L.analog_offset[c]) * mul[c];
        *out = std::isfinite(v) && std::abs(v) < 3e38 ? static_cast<float>(v) : kMissing;
      }
    }
  }
}

}  // namespace

Motion read_c3d_bytes(std::span<const std::byte> bytes, const std::string& name, Warnings* warnings) {
  Bytes in(bytes, name);
  Warnings local;
  const Layout L = parse_layout(in, &local, false);
  const C3dInfo& info = L.info;
  if (info.points == 0)
    throw FormatError(name, "byte 2",
                      "no point data (the file holds 0 3D points" +
                          std::string(info.analog_channels > 0 ? ", analog channels only)" : ")"));
  if (info.frames == 0) {
    if (info.frames_declared == 0)
      throw FormatError(name, "byte 8", "expected at least one frame, found a frame count of 0");
    throw FormatError(
        name, byte_place(static_cast<size_t>(info.data_start)),
        "expected at least one whole frame of " + std::to_string(L.frame_bytes) + " bytes, found " +
            std::to_string(in.size() - static_cast<size_t>(info.data_start)) + " bytes of data");
  }
  if (info.frames < info.frames_declared)
    local.push_back(name + ": data section holds " + std::to_string(info.frames) +
                    " whole frames, header promises " + std::to_string(info.frames_declared) + "; read " +
                    std::to_string(info.frames));

  Motion m(info.frames, info.labels, info.rate);
  m.meta.name = std::filesystem::path(name).stem().string();
  m.meta.source = name;
  const int P = info.points;
  const double scale = std::abs(info.scale) * info.unit_mm;  // integer storage: int16 -> mm
  // int16 x scale must fit a float (a double -> float conversion out of range is undefined)
  if (!info.float_storage && scale * 32768.0 > std::numeric_limits<float>::max())
    throw FormatError(name, "byte 12",
                      "expected an integer POINT:SCALE below 1e33, found " + std::to_string(info.scale));
  const float unit = static_cast<float>(info.unit_mm);
  in.require(static_cast<size_t>(info.data_start), static_cast<size_t>(info.frames) * L.frame_bytes,
             "the frames");
  for (int64_t f = 0; f < info.frames; ++f) {
    const uint8_t* p = in.ptr(static_cast<size_t>(info.data_start) + static_cast<size_t>(f) * L.frame_bytes);
    float* out = m.frame(f).data();
    for (int k = 0; k < P; ++k, out += 3) {
      float x, y, z;
      bool missing;
      if (info.float_storage) {
        x = in.f32_unchecked(p) * unit;
        y = in.f32_unchecked(p + 4) * unit;
        z = in.f32_unchecked(p + 8) * unit;
        const float residual = in.f32_unchecked(p + 12);
        missing = residual < 0 || std::isnan(residual);
        p += 16;
      } else {
        x = static_cast<float>(static_cast<int16_t>(in.u16_unchecked(p)) * scale);
        y = static_cast<float>(static_cast<int16_t>(in.u16_unchecked(p + 2)) * scale);
        z = static_cast<float>(static_cast<int16_t>(in.u16_unchecked(p + 4)) * scale);
        missing = static_cast<int16_t>(in.u16_unchecked(p + 6)) < 0;
        p += 8;
      }
      if (missing || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;  // stays NaN
      out[0] = x;
      out[1] = y;
      out[2] = z;
    }
  }
  read_analog(in, L, &m);
  m.first_frame = info.first_frame;
  m.events = info.events;
  m.meta.length_unit = info.unit_mm == 1.0      ? "mm"
                       : info.unit_mm == 10.0   ? "cm"
                       : info.unit_mm == 1000.0 ? "m"
                                                : "";
  if (warnings) warnings->insert(warnings->end(), local.begin(), local.end());
  return m;
}

Motion read_c3d(const std::filesystem::path& path, Warnings* warnings) {
  const auto bytes = slurp(path);
  return read_c3d_bytes(bytes, path.string(), warnings);
}

C3dInfo read_c3d_info(const std::filesystem::path& path, Warnings* warnings) {
  const auto bytes = slurp(path);
  const std::string name = path.string();
  Bytes in(bytes, name);
  return parse_layout(in, warnings, true).info;
}

// Over 80 lines: the file is built in one pass (data, parameter records, header), each block
// using the counts fixed by the one before; the blocks are commented inside.
void write_c3d(const Motion& motion, const std::filesystem::path& path) {
  motion.validate();
  const std::string where = "write_c3d " + path.string() + ": ";
  const size_t M = motion.markers.size();
  if (M == 0) throw InvalidArgument(where + "a C3D file needs at least one marker");
  if (M > 65535) throw InvalidArgument(where + "C3D holds at most 65535 points, found " + std::to_string(M));
  if (motion.num_frames == 0) throw InvalidArgument(where + "a C3D file needs at least one frame");
  if (motion.num_frames > 0xffffffffLL) throw InvalidArgument(where + "too many frames for C3D");
  if (motion.first_frame < 0 || motion.first_frame + motion.num_frames - 1 > 0xffffffffLL)
    throw InvalidArgument(where + "first frame number " + std::to_string(motion.first_frame) +
                          " does not fit C3D (0 .. 2^32 - 1)");
  auto check_names = [&](const std::vector<std::string>& names, const char* what) {
    size_t len = 1;
    for (const auto& n : names) {
      if (n.size() > 255)
        throw InvalidArgument(where + what + " longer than 255 bytes: " + n.substr(0, 40) + "...");
      len = std::max(len, n.size());
    }
    return len;
  };
  const size_t label_len = check_names(motion.markers, "marker name");
  const int64_t frames = motion.num_frames;
  const float rate = static_cast<float>(motion.fps);
  constexpr float kScale = -1.0f;  // negative: float storage; 1 unit per residual unit
  const std::string& lu = motion.meta.length_unit;
  const std::string unit = lu == "cm" || lu == "m" ? lu : "mm";
  const double unit_mm = unit == "cm" ? 10.0 : unit == "m" ? 1000.0 : 1.0;

  // Analog channels: C3D stores `per` samples of every channel after each frame's points.
  const AnalogData& an = motion.analog;
  const size_t C = an.names.size();
  int64_t per = 0;
  if (C > 0) {
    per = std::llround(an.rate / motion.fps);
    if (per < 1 || std::abs(static_cast<double>(per) * motion.fps - an.rate) > 1e-6 * an.rate)
      throw InvalidArgument(where + "the analog rate (" + std::to_string(an.rate) +
                            " Hz) must be an integer multiple of the frame rate (" +
                            std::to_string(motion.fps) + " Hz)");
    if (C * static_cast<size_t>(per) > 0xffffffu)
      throw InvalidArgument(where + "too many analog samples per frame for C3D");
    if (C > 65535) throw InvalidArgument(where + "C3D holds at most 65535 analog channels");
  }
  if (motion.events.size() > 255)
    throw InvalidArgument(where + "C3D's EVENT parameters hold at most 255 events, found " +
                          std::to_string(motion.events.size()));
  if (an.platforms.size() > 255)
    throw InvalidArgument(where + "at most 255 force platforms fit, found " +
                          std::to_string(an.platforms.size()));

  // Parameter records. Frame counts above 65535 go to POINT:FRAMES as a float and to
  // TRIAL:ACTUAL_*_FIELD as two 16-bit words (low, high), as Vicon and ezc3d do.
  std::vector<Record> recs;
  // Lists longer than 255 go to NAME, NAME2, NAME3, ... (dimensions are single bytes).
  auto add_strings = [&](const std::string& name, int group, const std::vector<std::string>& v) {
    const size_t len = check_names(v, (name + " entry").c_str());
    if (v.empty()) {
      recs.push_back(strings_param(name, group, {}, 1));
      return;
    }
    for (size_t start = 0, k = 1; start < v.size(); start += 255, ++k) {
      std::vector<std::string> chunk(
          v.begin() + static_cast<std::ptrdiff_t>(start),
          v.begin() + static_cast<std::ptrdiff_t>(std::min(v.size(), start + 255)));
      recs.push_back(strings_param(k == 1 ? name : name + std::to_string(k), group, chunk, len));
    }
  };
  auto float_array = [](const std::string& name, int group, const std::vector<float>& v,
                        std::vector<int> dims) {
    Record r{name, group, false, 4, std::move(dims), {}};
    for (float x : v) {
      const auto b = std::bit_cast<uint32_t>(x);
      for (int k = 0; k < 4; ++k) r.data += static_cast<char>(b >> (8 * k));
    }
    return r;
  };
  auto int_array = [](const std::string& name, int group, const std::vector<int>& v, std::vector<int> dims) {
    Record r{name, group, false, 2, std::move(dims), {}};
    for (int x : v) {
      const auto u = static_cast<uint16_t>(x);
      r.data += std::string{static_cast<char>(u & 0xff), static_cast<char>(u >> 8)};
    }
    return r;
  };
  recs.push_back(group_record("POINT", 1));
  recs.push_back(int_param("USED", 1, static_cast<uint16_t>(M)));
  recs.push_back(float_param("SCALE", 1, kScale));
  recs.push_back(float_param("RATE", 1, rate));
  const size_t data_start_index = recs.size();
  recs.push_back(int_param("DATA_START", 1, 0));  // patched below
  if (frames <= 65535)
    recs.push_back(int_param("FRAMES", 1, static_cast<uint16_t>(frames)));
  else
    recs.push_back(float_param("FRAMES", 1, static_cast<float>(frames)));
  for (size_t start = 0, k = 1; start < M; start += 255, ++k) {
    std::vector<std::string> chunk(
        motion.markers.begin() + static_cast<std::ptrdiff_t>(start),
        motion.markers.begin() + static_cast<std::ptrdiff_t>(std::min(M, start + 255)));
    recs.push_back(strings_param(k == 1 ? "LABELS" : "LABELS" + std::to_string(k), 1, chunk, label_len));
  }
  recs.push_back(string_param("UNITS", 1, unit));
  recs.push_back(group_record("ANALOG", 2));
  recs.push_back(int_param("USED", 2, static_cast<uint16_t>(C)));
  recs.push_back(float_param("RATE", 2, C > 0 ? static_cast<float>(an.rate) : rate));
  if (C > 0) {
    add_strings("LABELS", 2, an.names);
    std::vector<std::string> units = an.units, descriptions = an.descriptions;
    units.resize(C), descriptions.resize(C);
    add_strings("UNITS", 2, units);
    add_strings("DESCRIPTIONS", 2, descriptions);
    // Float storage: the values are written in their units, so every scale is 1 and offset 0.
    for (size_t start = 0, k = 1; start < C; start += 255, ++k) {
      const size_t n = std::min(C, start + 255) - start;
      const std::string sfx = k == 1 ? "" : std::to_string(k);
      recs.push_back(float_array("SCALE" + sfx, 2, std::vector<float>(n, 1.0f), {static_cast<int>(n)}));
      recs.push_back(int_array("OFFSET" + sfx, 2, std::vector<int>(n, 0), {static_cast<int>(n)}));
    }
    recs.push_back(float_param("GEN_SCALE", 2, 1.0f));
    recs.push_back(string_param("FORMAT", 2, "SIGNED"));
  }
  if (!an.platforms.empty()) {
    const size_t n = an.platforms.size();
    size_t per_plate = 1;
    for (const auto& fp : an.platforms) per_plate = std::max(per_plate, fp.channels.size());
    if (per_plate > 255) throw InvalidArgument(where + "a force platform has more than 255 channels");
    std::vector<int> types, chans;
    std::vector<float> corners, origin;
    for (const auto& fp : an.platforms) {
      types.push_back(fp.type);
      for (size_t c = 0; c < per_plate; ++c) chans.push_back(c < fp.channels.size() ? fp.channels[c] : 0);
      for (float v : fp.corners) corners.push_back(static_cast<float>(v / unit_mm));
      for (float v : fp.origin) origin.push_back(static_cast<float>(v / unit_mm));
    }
    const int ni = static_cast<int>(n);
    recs.push_back(group_record("FORCE_PLATFORM", 4));
    recs.push_back(int_param("USED", 4, static_cast<uint16_t>(n)));
    recs.push_back(int_array("TYPE", 4, types, {ni}));
    recs.push_back(int_array("ZERO", 4, {1, 0}, {2}));
    recs.push_back(int_array("CHANNEL", 4, chans, {static_cast<int>(per_plate), ni}));
    recs.push_back(float_array("CORNERS", 4, corners, {3, 4, ni}));
    recs.push_back(float_array("ORIGIN", 4, origin, {3, ni}));
  }
  if (!motion.events.empty()) {
    // The ezc3d/BTK layout: TIMES as (minutes, seconds) float pairs, one label, context,
    // description and subject per event.
    const int n = static_cast<int>(motion.events.size());
    std::vector<std::string> labels, contexts, descriptions, subjects;
    std::vector<float> times;
    for (const auto& e : motion.events) {
      labels.push_back(e.label), contexts.push_back(e.context), descriptions.push_back(e.description);
      subjects.push_back(e.subject);
      const double minutes = std::floor(e.time_s / 60.0);
      times.push_back(static_cast<float>(minutes));
      times.push_back(static_cast<float>(e.time_s - minutes * 60.0));
    }
    recs.push_back(group_record("EVENT", 5));
    recs.push_back(int_param("USED", 5, static_cast<uint16_t>(n)));
    recs.push_back(float_array("TIMES", 5, times, {2, n}));
    add_strings("CONTEXTS", 5, contexts);
    add_strings("LABELS", 5, labels);
    add_strings("DESCRIPTIONS", 5, descriptions);
    add_strings("SUBJECTS", 5, subjects);
    recs.push_back(int_array("ICON_IDS", 5, std::vector<int>(static_cast<size_t>(n), 0), {n}));
    recs.push_back(int_array("GENERIC_FLAGS", 5, std::vector<int>(static_cast<size_t>(n), 0), {n}));
  }
  const int64_t first = motion.first_frame, last = first + frames - 1;
  recs.push_back(group_record("TRIAL", 3));
  recs.push_back(int_array_param(
      "ACTUAL_START_FIELD", 3, {static_cast<uint16_t>(first & 0xffff), static_cast<uint16_t>(first >> 16)}));
  recs.push_back(int_array_param("ACTUAL_END_FIELD", 3,
                                 {static_cast<uint16_t>(last & 0xffff), static_cast<uint16_t>(last >> 16)}));
  for (const auto& r : recs)
    if (r.name.size() + r.dims.size() + r.data.size() + 8 > 32767)
      throw InvalidArgument(where + "parameter " + r.name + " is too large for one C3D record");

  auto encode_params = [&](uint16_t data_block) {
    recs[data_start_index] = int_param("DATA_START", 1, data_block);
    Writer w;
    w.u8(1);
    w.u8(kKey);
    w.u8(0);  // block count, patched
    w.u8(kIntel);
    for (size_t i = 0; i < recs.size(); ++i) write_record(w, recs[i], i + 1 == recs.size());
    w.u8(0);  // a zero name length after the last record, for readers that look for it
    w.pad_to_block();
    return w.buf;
  };
  std::string params = encode_params(0);
  const size_t param_blocks = params.size() / kBlock;
  if (param_blocks > 255 || 2 + param_blocks > 65535)
    throw InvalidArgument(where + "parameter section too large for C3D");
  const auto data_block = static_cast<uint16_t>(2 + param_blocks);
  params = encode_params(data_block);
  params[2] = static_cast<char>(param_blocks);

  // Header: a first frame above 65535 keeps its low word here and the whole number in
  // TRIAL:ACTUAL_START_FIELD; a last frame above 65535 is written as 65535 (readers then take
  // POINT:FRAMES or the TRIAL fields).
  const uint16_t hdr_first = static_cast<uint16_t>(first & 0xffff);
  const uint16_t hdr_last = last > 65535 ? 65535 : static_cast<uint16_t>(last);
  Writer h;
  h.u8(2);  // parameter section starts at block 2
  h.u8(kKey);
  h.u16(static_cast<uint16_t>(M));
  h.u16(static_cast<uint16_t>((C * static_cast<size_t>(per)) & 0xffff));  // analog samples per frame
  h.u16(hdr_first);
  h.u16(first > 65535 ? static_cast<uint16_t>(65535) : hdr_last);
  h.u16(0);  // max interpolation gap
  h.f32(kScale);
  h.u16(data_block);
  h.u16(static_cast<uint16_t>(per));  // analog samples per 3D frame
  h.f32(rate);
  h.pad_to_block();

  Writer d;
  d.buf.reserve(static_cast<size_t>(frames) * (M * 16 + C * static_cast<size_t>(per) * 4));
  const float inv = static_cast<float>(1.0 / unit_mm);
  for (int64_t f = 0; f < frames; ++f) {
    for (size_t k = 0; k < M; ++k) {
      const float* p = motion.at(f, static_cast<int>(k));
      if (std::isnan(p[0]) || std::isnan(p[1]) || std::isnan(p[2])) {
        d.f32(0);
        d.f32(0);
        d.f32(0);
        d.f32(-1.0f);  // residual -1: missing
      } else {
        d.f32(unit_mm == 1.0 ? p[0] : p[0] * inv);
        d.f32(unit_mm == 1.0 ? p[1] : p[1] * inv);
        d.f32(unit_mm == 1.0 ? p[2] : p[2] * inv);
        d.f32(0.0f);
      }
    }
    for (int64_t s = 0; s < per; ++s) {
      const int64_t at = f * per + s;
      for (size_t c = 0; c < C; ++c) d.f32(at < an.num_samples ? an.at(at, static_cast<int>(c)) : 0.0f);
    }
  }
  d.pad_to_block();

  // Write next to the target and rename, so a failure never leaves a half-written file.
  auto tmp = path;
  tmp += ".tmp-qm";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      const auto parent = path.parent_path();
      if (!parent.empty() && !std::filesystem::is_directory(parent))
        throw Error(path.string() + ": cannot write: the folder " + parent.string() + " does not exist");
      throw Error(path.string() + ": cannot open the file for writing");
    }
    out.write(h.buf.data(), static_cast<std::streamsize>(h.buf.size()));
    out.write(params.data(), static_cast<std::streamsize>(params.size()));
    out.write(d.buf.data(), static_cast<std::streamsize>(d.buf.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw Error("write_c3d: cannot write " + path.string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error("write_c3d: cannot rename the output to " + path.string());
  }
}

}  // namespace quadmotion::io

namespace quadmotion::io::detail {

namespace {
// C3D header word 1: the parameter section's block number, 0x50 ('P') in byte 2.
bool sniff_c3d(std::string_view head) { return head.size() >= 512 && head[1] == 'P'; }

Motion read_c3d_row(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  Motion m = read_c3d(path, warnings);
  apply_read_options(&m, options, path, "c3d", warnings);
  return m;
}

Motion read_c3d_memory(std::span<const std::byte> bytes, const std::string& name, const ReadOptions& options,
                       Warnings* warnings) {
  Motion m = read_c3d_bytes(bytes, name, warnings);
  apply_memory_options(&m, options, false);
  return m;
}
}  // namespace

const FormatSpec& c3d_format() {
  static const FormatSpec spec{
      .format = Format::kC3d,
      .name = "c3d",
      .title = "C3D",
      .extensions = {".c3d"},
      .extension_decides = true,
      .sniff_scope = SniffScope::kAnyExtension,
      .sniff = sniff_c3d,
      .binary = true,
      .z_up_by_default = true,
      .holds = kHoldsAnalog | kHoldsForcePlatforms | kHoldsEvents | kHoldsLengthUnit,
      .read = read_c3d_row,
      .read_memory = read_c3d_memory,
      .write = write_c3d,
  };
  return spec;
}

}  // namespace quadmotion::io::detail
