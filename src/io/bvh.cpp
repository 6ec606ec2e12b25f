// BVH (Biovision hierarchy) reader: skeleton, per-joint channels in any order, forward
// kinematics to global joint positions, units to millimetres and Y up to Z up.
//
// Conventions (docs/formats.md): every joint and every End Site becomes one marker, in the
// order they appear in the file (depth first); an End Site is named "<Parent>Site". The
// global transform of a joint is parent_global * translate(offset + position channels) * R,
// where R is the product of the joint's rotation channels in the order they are listed
// (e.g. "Zrotation Xrotation Yrotation" gives R = Rz * Rx * Ry, angles in degrees). The
// joint's position is the translation of its global transform.
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "io/formats_internal.hpp"
#include "io/text_util.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::io {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxDepth = 256;                 // deeper nesting is rejected (no stack overflow)
constexpr size_t kMaxOutputFloats = 1u << 27;  // 512 MB of positions; larger is rejected
constexpr double kCmuUnitMm = 56.444;          // CMU BVH: 1 unit = 1/0.45 inch

enum Channel : uint8_t { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };

struct Joint {
  std::string name;
  int parent = -1;
  std::array<double, 3> offset{0, 0, 0};
  std::vector<Channel> channels;
  int first_column = 0;  // index of the joint's first channel in a frame line
  int64_t line = 0;
};

using Mat3 = std::array<double, 9>;  // row major

Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return r;
}

Mat3 axis_rotation(Channel axis, double degrees) {
  const double a = degrees * kPi / 180.0, c = std::cos(a), s = std::sin(a);
  switch (axis) {
    case kXrot:
      return {1, 0, 0, 0, c, -s, 0, s, c};
    case kYrot:
      return {c, 0, s, 0, 1, 0, -s, 0, c};
    default:  // kZrot
      return {c, -s, 0, s, c, 0, 0, 0, 1};
  }
}

// Tokens of the hierarchy: runs of non-blank characters, with '{' and '}' always single
// tokens. Tracks line numbers for messages.
class Tokenizer {
 public:
  Tokenizer(std::string_view text, const std::string& file) : text_(text), file_(file) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
  }

  // Next token, or empty at end of input; line() is the line it started on.
  std::string_view next() {
    skip_blank();
    line_ = cur_line_;
    if (pos_ >= text_.size()) return {};
    const size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') return text_.substr(pos_++, 1);
    while (pos_ < text_.size() && !detail::is_space(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}')
      ++pos_;
    return text_.substr(start, pos_ - start);
  }
  std::string_view peek() {
    const size_t p = pos_;
    const int64_t l = cur_line_, tl = line_;
    auto t = next();
    pos_ = p, cur_line_ = l, line_ = tl;
    return t;
  }
  // The rest of the current line up to a '{' (a joint name may contain spaces), trimmed.
  std::string_view rest_of_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    line_ = cur_line_;
    const size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r' && text_[pos_] != '{') ++pos_;
    return detail::trim(text_.substr(start, pos_ - start));
  }
  double number(const char* what) {
    auto t = next();
    double v = 0;
    if (!detail::parse_double(t, &v)) fail("expected " + std::string(what) + ", found " + found(t));
    return v;
  }
  void expect(std::string_view want, const std::string& context) {
    auto t = next();
    if (t != want) fail("expected '" + std::string(want) + "'" + context + ", found " + found(t));
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError(file_, detail::line_place(line_), what);
  }
  static std::string found(std::string_view t) { return t.empty() ? "end of file" : detail::shown(t); }
  int64_t line() const { return line_; }
  size_t pos() const { return pos_; }
  std::string_view rest() const { return text_.substr(pos_); }
  int64_t current_line() const { return cur_line_; }

 private:
  void skip_blank() {
    while (pos_ < text_.size() && detail::is_space(text_[pos_])) {
      if (text_[pos_] == '\n')
        ++cur_line_;
      else if (text_[pos_] == '\r' && (pos_ + 1 >= text_.size() || text_[pos_ + 1] != '\n'))
        ++cur_line_;
      ++pos_;
    }
  }
  std::string_view text_;
  const std::string& file_;
  size_t pos_ = 0;
  int64_t cur_line_ = 1, line_ = 1;
};

bool parse_channel(std::string_view t, Channel* c) {
  static constexpr std::string_view names[] = {"Xposition", "Yposition", "Zposition",
                                               "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (detail::iequals(t, names[i])) return *c = static_cast<Channel>(i), true;
  return false;
}

class HierarchyParser {
 public:
  HierarchyParser(Tokenizer* tok, std::vector<Joint>* joints) : tok_(*tok), joints_(*joints) {}

  // Parses "ROOT ..." / "JOINT ..." after the keyword, recursively.
  void joint(int parent, int depth) {
    if (depth > kMaxDepth) tok_.fail("hierarchy nested deeper than " + std::to_string(kMaxDepth) + " joints");
    auto name = tok_.rest_of_line();
    if (name.empty()) tok_.fail("expected a joint name");
    const int self = add(std::string(name), parent, tok_.line());
    const int64_t open_line = tok_.line();
    tok_.expect("{", " after joint " + detail::shown(name));
    bool have_offset = false;
    for (;;) {
      auto t = tok_.next();
      if (t == "}") break;
      if (t == "OFFSET") {
        if (have_offset) tok_.fail("second OFFSET in joint " + detail::shown(joints_[self].name));
        for (int a = 0; a < 3; ++a) joints_[self].offset[a] = tok_.number("an OFFSET value");
        have_offset = true;
      } else if (t == "CHANNELS") {
        channels(self);
      } else if (t == "JOINT") {
        joint(self, depth + 1);
      } else if (t == "End") {
        end_site(self);
      } else if (t.empty()) {
        tok_.fail("expected '}' closing joint " + detail::shown(joints_[self].name) + " (opened on line " +
                  std::to_string(open_line) + "), found end of file");
      } else {
        tok_.fail("expected OFFSET, CHANNELS, JOINT, End Site or '}' in joint " +
                  detail::shown(joints_[self].name) + ", found " + Tokenizer::found(t));
      }
    }
    if (!have_offset)
      throw FormatError(file(), detail::line_place(open_line),
                        "joint " + detail::shown(joints_[self].name) + " has no OFFSET");
  }

  int total_channels() const { return columns_; }

 private:
  const std::string& file() const { return file_name_; }

  int add(std::string name, int parent, int64_t line) {
    if (!names_.insert(name).second) tok_.fail("joint name " + detail::shown(name) + " appears twice");
    if (joints_.size() >= 100000) tok_.fail("more than 100000 joints");
    Joint j;
    j.name = std::move(name);
    j.parent = parent;
    j.first_column = columns_;
    j.line = line;
    joints_.push_back(std::move(j));
    return static_cast<int>(joints_.size()) - 1;
  }

  void channels(int self) {
    auto t = tok_.next();
    int64_t n = 0;
    if (!detail::parse_int(t, &n) || n < 0 || n > 6)
      tok_.fail("expected a channel count from 0 to 6, found " + Tokenizer::found(t));
    auto& j = joints_[self];
    if (!j.channels.empty()) tok_.fail("second CHANNELS in joint " + detail::shown(j.name));
    // Channels must come before child joints so that columns stay in file order.
    if (static_cast<size_t>(self) + 1 != joints_.size())
      tok_.fail("CHANNELS of joint " + detail::shown(j.name) + " after its child joints");
    for (int64_t i = 0; i < n; ++i) {
      auto c = tok_.next();
      Channel ch;
      if (!parse_channel(c, &ch))
        tok_.fail("CHANNELS " + std::to_string(n) + " of joint " + detail::shown(j.name) +
                  ": expected channel " + std::to_string(i + 1) + " (Xposition ... Zrotation), found " +
                  Tokenizer::found(c));
      for (Channel e : j.channels)
        if (e == ch)
          tok_.fail("channel " + detail::shown(c) + " listed twice in joint " + detail::shown(j.name));
      j.channels.push_back(ch);
    }
    j.first_column = columns_;
    columns_ += static_cast<int>(n);
  }

  void end_site(int parent) {
    auto site = tok_.rest_of_line();  // "Site" (some writers add a name; ignored)
    if (site.substr(0, 4) != "Site")
      tok_.fail("expected 'Site' after 'End', found " + Tokenizer::found(site));
    const int64_t open_line = tok_.line();
    std::string name = joints_[parent].name + "Site";
    for (int k = 2; has(name); ++k) name = joints_[parent].name + "Site" + std::to_string(k);
    const int self = add(name, parent, open_line);
    tok_.expect("{", " after End Site");
    bool have_offset = false;
    for (;;) {
      auto t = tok_.next();
      if (t == "}") break;
      if (t == "OFFSET" && !have_offset) {
        for (int a = 0; a < 3; ++a) joints_[self].offset[a] = tok_.number("an OFFSET value");
        have_offset = true;
      } else if (t.empty()) {
        tok_.fail("expected '}' closing the End Site of " + detail::shown(joints_[parent].name) +
                  " (opened on line " + std::to_string(open_line) + "), found end of file");
      } else {
        tok_.fail("expected OFFSET or '}' in the End Site of " + detail::shown(joints_[parent].name) +
                  ", found " + Tokenizer::found(t));
      }
    }
    if (!have_offset)
      throw FormatError(file(), detail::line_place(open_line),
                        "End Site of " + detail::shown(joints_[parent].name) + " has no OFFSET");
  }

  bool has(const std::string& name) const { return names_.count(name) > 0; }

 public:
  std::string file_name_;

 private:
  Tokenizer& tok_;
  std::vector<Joint>& joints_;
  std::unordered_set<std::string> names_;
  int columns_ = 0;
};

// Length of the longest chain of offsets from a root to a leaf, in file units (root
// offsets excluded: they place the skeleton, they do not size it).
double longest_chain(const std::vector<Joint>& joints) {
  std::vector<double> reach(joints.size(), 0.0);
  double best = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const auto& j = joints[i];
    if (j.parent < 0) continue;
    const double len =
        std::sqrt(j.offset[0] * j.offset[0] + j.offset[1] * j.offset[1] + j.offset[2] * j.offset[2]);
    reach[i] = reach[static_cast<size_t>(j.parent)] + len;
    best = std::max(best, reach[i]);
  }
  return best;
}

// Unit when the caller gives none, from the size of the skeleton: animal and human chains
// are 0.3-3 m long, CMU units put a human leg at about 17 units, centimetres at about 90.
double guess_unit_mm(double chain, std::string* assumption) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", chain);
  const std::string size = std::string("longest joint chain is ") + buf + " units";
  if (chain < 5.0) return *assumption = size + ", assuming metres", 1000.0;
  if (chain < 40.0) return *assumption = size + ", assuming CMU units (56.444 mm)", kCmuUnitMm;
  if (chain < 400.0) return *assumption = size + ", assuming centimetres", 10.0;
  return *assumption = size + ", assuming millimetres", 1.0;
}

}  // namespace

Motion read_bvh_text(std::string_view text, const std::string& name, const ReadOptions& options,
                     Warnings* warnings) {
  if (!(options.unit_mm >= 0) || !std::isfinite(options.unit_mm))
    throw InvalidArgument("BVH unit must be a positive number of millimetres, found " +
                          std::to_string(options.unit_mm));
  Tokenizer tok(text, name);
  std::vector<Joint> joints;
  HierarchyParser hierarchy(&tok, &joints);
  hierarchy.file_name_ = name;

  tok.expect("HIERARCHY", " at the start of a BVH file");
  for (;;) {
    auto t = tok.next();
    if (t == "ROOT") {
      hierarchy.joint(-1, 0);
    } else if (t == "MOTION") {
      break;
    } else {
      tok.fail(std::string(joints.empty() ? "expected ROOT" : "expected ROOT or MOTION") + ", found " +
               Tokenizer::found(t));
    }
  }
  if (joints.empty()) tok.fail("expected ROOT before MOTION");
  const int columns = hierarchy.total_channels();

  // "Frames: N" and "Frame Time: T" (the colon may stand apart).
  auto t = tok.next();
  if (t == "Frames") t = tok.next(), t = (t == ":") ? std::string_view("Frames:") : std::string_view("?");
  if (t != "Frames:") tok.fail("expected 'Frames:' after MOTION, found " + Tokenizer::found(t));
  int64_t declared = 0;
  t = tok.next();
  if (!detail::parse_int(t, &declared) || declared < 0)
    tok.fail("expected a frame count after 'Frames:', found " + Tokenizer::found(t));
  t = tok.next();
  if (t != "Frame") tok.fail("expected 'Frame Time:', found " + Tokenizer::found(t));
  t = tok.next();
  if (t == "Time") t = tok.next(), t = (t == ":") ? std::string_view("Time:") : std::string_view("?");
  if (t != "Time:") tok.fail("expected 'Frame Time:', found " + Tokenizer::found(t));
  const double frame_time = tok.number("a frame time in seconds");
  if (!(frame_time > 0)) tok.fail("frame time must be positive, found " + std::to_string(frame_time));
  if (declared > 0 && columns == 0) tok.fail("the hierarchy declares no channels, so frames hold no motion");

  // Frame lines: exactly `columns` numbers each, one frame per line, blank lines skipped.
  detail::Lines lines(tok.rest());
  std::string_view line;
  lines.next(&line);  // the remainder of the "Frame Time" line
  if (!detail::is_blank(line)) tok.fail("unexpected text after the frame time: " + detail::shown(line));
  const int64_t line0 = tok.line() - 1;  // file line = line0 + lines.number()
  std::vector<double> values;
  // Each value takes at least two bytes, which bounds the reservation whatever 'Frames:' says.
  const int64_t fit = static_cast<int64_t>(text.size() / (2 * static_cast<size_t>(std::max(columns, 1)))) + 1;
  values.reserve(static_cast<size_t>(std::min(declared, fit)) * static_cast<size_t>(columns));
  std::vector<std::string_view> cells;
  int64_t frames = 0, last_line = tok.line();
  while (frames < declared) {
    if (!lines.next(&line)) {
      throw FormatError(name, detail::line_place(last_line),
                        "'Frames: " + std::to_string(declared) + "' promises " + std::to_string(declared) +
                            " frames, the file holds " + std::to_string(frames));
    }
    if (detail::is_blank(line)) continue;
    last_line = line0 + lines.number();
    detail::split_runs(line, " \t\f\v", &cells);
    if (cells.size() != static_cast<size_t>(columns))
      throw FormatError(name, detail::line_place(last_line),
                        "frame " + std::to_string(frames + 1) + ": expected " + std::to_string(columns) +
                            " channel values, found " + std::to_string(cells.size()));
    for (size_t c = 0; c < cells.size(); ++c) {
      double v = 0;
      if (!detail::parse_double(cells[c], &v))
        throw FormatError(name, detail::line_place(last_line),
                          "frame " + std::to_string(frames + 1) + ", value " + std::to_string(c + 1) +
                              ": expected a number, found " + detail::shown(cells[c]));
      values.push_back(v);
    }
    ++frames;
  }
  int64_t extra = 0;
  while (lines.next(&line))
    if (!detail::is_blank(line)) ++extra;
  if (extra > 0 && warnings)
    warnings->push_back(name + ": ignored " + std::to_string(extra) + " lines after the " +
                        std::to_string(declared) + " frames that 'Frames:' declares");

  if (static_cast<double>(frames) * static_cast<double>(joints.size()) * 3.0 >
      static_cast<double>(kMaxOutputFloats))
    throw FormatError(name, "",
                      "motion too large: " + std::to_string(frames) + " frames x " +
                          std::to_string(joints.size()) + " joints");

  double unit_mm = options.unit_mm;
  if (unit_mm == 0) {
    std::string assumption;
    unit_mm = guess_unit_mm(longest_chain(joints), &assumption);
    if (warnings)
      warnings->push_back(name + ": BVH unit not given: " + assumption +
                          " (pass --unit mm|cm|m to override)");
  }
  const UpAxis up = options.up.value_or(UpAxis::kY);

  std::vector<std::string> names;
  names.reserve(joints.size());
  for (const auto& j : joints) names.push_back(j.name);
  Motion motion(frames, std::move(names), detail::snap_rate(1.0 / frame_time));

  // Forward kinematics; parents precede their children in file order.
  const size_t nj = joints.size();
  std::vector<Mat3> rot(nj);
  std::vector<std::array<double, 3>> pos(nj);
  for (int64_t f = 0; f < frames; ++f) {
    const double* v = values.data() + f * columns;
    for (size_t i = 0; i < nj; ++i) {
      const Joint& j = joints[i];
      std::array<double, 3> local = j.offset;
      Mat3 r{1, 0, 0, 0, 1, 0, 0, 0, 1};
      for (size_t c = 0; c < j.channels.size(); ++c) {
        const Channel ch = j.channels[c];
        const double x = v[j.first_column + static_cast<int>(c)];
        if (ch <= kZpos)
          local[ch] += x;
        else
          r = mul(r, axis_rotation(ch, x));
      }
      if (j.parent < 0) {
        rot[i] = r, pos[i] = local;
      } else {
        const Mat3& pr = rot[static_cast<size_t>(j.parent)];
        const auto& pp = pos[static_cast<size_t>(j.parent)];
        for (int a = 0; a < 3; ++a)
          pos[i][a] = pp[a] + pr[a * 3] * local[0] + pr[a * 3 + 1] * local[1] + pr[a * 3 + 2] * local[2];
        rot[i] = mul(pr, r);
      }
      const auto p = detail::to_z_up(up, pos[i][0] * unit_mm, pos[i][1] * unit_mm, pos[i][2] * unit_mm);
      float* out = motion.at(f, static_cast<int>(i));
      out[0] = static_cast<float>(p[0]), out[1] = static_cast<float>(p[1]), out[2] = static_cast<float>(p[2]);
    }
  }
  motion.meta.name = name;
  return motion;
}

Motion read_bvh(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  const std::string text = detail::slurp(path);
  Motion m = read_bvh_text(text, path.string(), options, warnings);
  m.meta.name = path.stem().string();
  m.meta.source = path.string();
  return m;
}

}  // namespace quadmotion::io

namespace quadmotion::io::detail {

namespace {
bool sniff_bvh(std::string_view head) { return trim(first_line(head)).substr(0, 9) == "HIERARCHY"; }

Motion read_bvh_row(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  Motion m = read_bvh(path, options, warnings);
  override_rate(&m, options.fps, path.string(), warnings);
  return m;
}

Motion read_bvh_memory(std::span<const std::byte> bytes, const std::string& name, const ReadOptions& options,
                       Warnings* warnings) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  Motion m = read_bvh_text(text, name, options, warnings);
  apply_memory_options(&m, options, true);
  return m;
}
}  // namespace

const FormatSpec& bvh_format() {
  static const FormatSpec spec{
      .format = Format::kBvh,
      .name = "bvh",
      .title = "BVH",
      .extensions = {".bvh"},
      .extension_decides = true,
      .sniff_scope = SniffScope::kAnyExtension,
      .sniff = sniff_bvh,
      .read = read_bvh_row,
      .read_memory = read_bvh_memory,
      .read_only_reason =
          "BVH is read only: a BVH file is a skeleton with joint rotations and quadmotion keeps "
          "joint positions; write c3d, trc or csv",
  };
  return spec;
}

}  // namespace quadmotion::io::detail
