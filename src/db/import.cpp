// Import pipeline: read -> metadata -> marker set -> gap fill -> swap repair -> resample ->
// add to the database, a whole batch in one transaction (see include/quadmotion/import.hpp).
#include "quadmotion/import.hpp"

#include <algorithm>
#include <cmath>

#include "quadmotion/error.hpp"
#include "quadmotion/io_formats.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::db {

namespace {

std::string strip_prefix(const std::string& m) {
  const std::string p = "quadmotion: ";
  return m.rfind(p, 0) == 0 ? m.substr(p.size()) : m;
}

// Re-throws `e` with the file named in front unless the message already names it, keeping
// the exception's type so callers can still tell input errors from database errors.
[[noreturn]] void rethrow_naming(const std::string& file) {
  try {
    throw;
  } catch (const FormatError& e) {
    if (std::string(e.what()).find(file) != std::string::npos) throw;
    throw FormatError(file, "", strip_prefix(e.what()));
  } catch (const InvalidArgument& e) {
    if (std::string(e.what()).find(file) != std::string::npos) throw;
    throw InvalidArgument(file + ": " + strip_prefix(e.what()));
  } catch (const DatabaseError& e) {
    if (std::string(e.what()).find(file) != std::string::npos) throw;
    throw DatabaseError(file + ": " + strip_prefix(e.what()));
  } catch (const Error& e) {
    if (std::string(e.what()).find(file) != std::string::npos) throw;
    throw Error(file + ": " + strip_prefix(e.what()));
  } catch (const std::exception& e) {
    throw Error(file + ": " + e.what());
  }
}

std::string join(const std::vector<std::string>& v, const std::string& sep, size_t max = 12) {
  std::string s;
  for (size_t i = 0; i < v.size() && i < max; ++i) s += (i ? sep : "") + v[i];
  if (v.size() > max) s += sep + "... (" + std::to_string(v.size()) + " in all)";
  return s;
}

// A template split into literal text and placeholders.
struct Piece {
  bool field = false;
  std::string text;  // literal text, or the field name
};

std::vector<Piece> parse_template(const std::string& templ) {
  std::vector<Piece> out;
  std::string lit;
  for (size_t i = 0; i < templ.size(); ++i) {
    if (templ[i] != '{') {
      lit += templ[i];
      continue;
    }
    size_t close = templ.find('}', i);
    if (close == std::string::npos)
      throw InvalidArgument("name template '" + templ + "': unclosed '{' at character " +
                            std::to_string(i + 1));
    std::string f = templ.substr(i + 1, close - i - 1);
    if (f != "subject" && f != "session" && f != "label" && f != "take")
      throw InvalidArgument("name template '" + templ + "': unknown placeholder {" + f +
                            "}, expected {subject}, {session}, {label} or {take}");
    if (!lit.empty()) out.push_back({false, lit});
    lit.clear();
    out.push_back({true, f});
    i = close;
  }
  if (!lit.empty()) out.push_back({false, lit});
  return out;
}

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Backtracking match: fields take the shortest text that lets the rest match ({take}:
// digits only, longest run first so "walk00" gives take "00" and not "0").
bool match_from(const std::vector<Piece>& pieces, size_t pi, const std::string& s, size_t si, NameFields* f) {
  if (pi == pieces.size()) return si == s.size();
  const Piece& p = pieces[pi];
  if (!p.field) {
    if (s.compare(si, p.text.size(), p.text) != 0) return false;
    return match_from(pieces, pi + 1, s, si + p.text.size(), f);
  }
  std::string* slot = p.text == "subject"   ? &f->subject
                      : p.text == "session" ? &f->session
                      : p.text == "label"   ? &f->label
                                            : &f->take;
  if (p.text == "take") {
    size_t end = si;
    while (end < s.size() && is_digit(s[end])) ++end;
    for (size_t e = end; e > si; --e) {
      if (match_from(pieces, pi + 1, s, e, f)) {
        *slot = s.substr(si, e - si);
        return true;
      }
    }
    return false;
  }
  for (size_t e = si + 1; e <= s.size(); ++e) {
    if (match_from(pieces, pi + 1, s, e, f)) {
      *slot = s.substr(si, e - si);
      return true;
    }
  }
  return false;
}

}  // namespace

bool ImportOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (fps < 0 || !std::isfinite(fps))
    return fail("fps must be >= 0 (0 = from the file), found " + std::to_string(fps));
  if (resample_hz < 0 || !std::isfinite(resample_hz))
    return fail("resample rate must be >= 0 Hz (0 = no resampling), found " + std::to_string(resample_hz));
  if (max_gap_seconds < 0 || !std::isfinite(max_gap_seconds))
    return fail("max gap must be >= 0 s, found " + std::to_string(max_gap_seconds));
  if (!meta_from_name.empty()) {
    try {
      parse_template(meta_from_name);
    } catch (const Error& e) {
      return fail(strip_prefix(e.what()));
    }
  }
  if (io::is_2d_format(format))
    return fail("2D keypoint files cannot be imported as 3D motion (format " + io::format_name(format) + ")");
  return true;
}

bool match_name_template(const std::string& templ, const std::string& name, NameFields* fields) {
  auto pieces = parse_template(templ);
  NameFields f;
  if (!match_from(pieces, 0, name, 0, &f)) return false;
  if (fields) *fields = f;
  return true;
}

MarkerSet other_markerset(const std::vector<std::string>& markers) {
  MarkerSet s;
  s.name = "other";
  for (const auto& m : markers) s.markers.emplace_back(m, Role::kOther);
  return s;
}

bool has_no_roles(const MarkerSet& set) {
  for (const auto& [name, role] : set.markers)
    if (role != Role::kOther) return false;
  return true;
}

namespace {
// Over 80 lines: the import steps in their required order (metadata, marker set and roles,
// gap filling, swap repair at the source rate, resampling, summary).
PreparedTrial prepare_motion_impl(Motion motion, const ImportOptions& options, const std::string& file) {
  std::string why;
  if (!options.IsValid(&why)) throw InvalidArgument("import options: " + why);
  PreparedTrial out;
  ImportSummary& sum = out.summary;
  sum.file = file.empty() ? motion.meta.source : file;
  const std::string where = sum.file.empty() ? motion.meta.name : sum.file;
  if (motion.meta.name.empty()) motion.meta.name = std::filesystem::path(where).stem().string();
  if (motion.meta.name.empty()) throw InvalidArgument(where + ": the motion has no name");

  if (!options.meta_from_name.empty()) {
    NameFields f;
    if (!match_name_template(options.meta_from_name, motion.meta.name, &f))
      throw InvalidArgument(where + ": name '" + motion.meta.name + "' does not match the template '" +
                            options.meta_from_name + "'");
    if (!f.subject.empty()) motion.meta.subject = f.subject;
    if (!f.session.empty()) motion.meta.session = f.session;
    if (!f.label.empty()) motion.meta.label = f.label;
    if (!f.take.empty()) motion.meta.take = f.take;
  }
  if (!options.subject.empty()) motion.meta.subject = options.subject;
  if (!options.session.empty()) motion.meta.session = options.session;
  if (!options.label.empty()) motion.meta.label = options.label;
  if (!options.take.empty()) motion.meta.take = options.take;
  if (options.fps > 0) motion.fps = options.fps;
  motion.validate();
  sum.source_fps = motion.fps;

  if (!options.markerset.empty()) {
    out.markerset = resolve_markerset(options.markerset);
  } else if (auto detected = detect_markerset(motion.markers)) {
    out.markerset = *detected;
  } else {
    // Stored as markers without roles: search, recognition and cycles refuse such a trial
    // by name (trial_markerset) until a marker set with roles is given.
    out.markerset = other_markerset(motion.markers);
    sum.warnings.push_back(where + ": no built-in marker set (" + join(builtin_markerset_names(), ", ") +
                           ") fits its markers; stored with marker set 'other' (no roles): the quadruped "
                           "features need roles, give --markerset NAME|FILE for them");
  }
  if (!has_no_roles(out.markerset)) resolve_roles(out.markerset, motion);  // throws naming the missing roles

  if (options.max_gap_seconds > 0) {
    prepare::GapFillOptions g;
    g.max_gap_seconds = options.max_gap_seconds;
    prepare::GapFillSummary gs = prepare::fill_gaps(motion, g);
    for (const auto& m : gs.markers) {
      sum.gaps_filled += m.filled;
      sum.gaps_left += m.left;
      if (m.left > 0)
        sum.warnings.push_back(m.marker + ": " + std::to_string(m.left) + " gap(s) longer than " +
                               std::to_string(options.max_gap_seconds) + " s left missing (" +
                               std::to_string(m.frames_left) + " frames, longest " +
                               std::to_string(m.longest_left) + ")");
    }
    sum.samples_filled = gs.samples_filled;
  }

  // Swaps are repaired at the source rate, before the low-pass filter would smear them.
  if (options.fix_swaps) {
    prepare::QualityReport q = prepare::check_quality(motion, out.markerset);
    if (!q.swaps.empty()) {
      prepare::fix_swaps(motion, q.swaps);
      for (const auto& s : q.swaps)
        out.annotations.push_back(
            {0, 0, s.first_frame, s.last_frame, "swap-fix", s.marker_a + "<->" + s.marker_b, "import"});
      sum.swaps_fixed = static_cast<int>(q.swaps.size());
    }
  }

  if (options.resample_hz > 0 && std::abs(options.resample_hz - motion.fps) > 1e-9) {
    const double ratio = options.resample_hz / motion.fps;
    prepare::ResampleOptions r;
    r.target_fps = options.resample_hz;
    Motion res = prepare::resample(motion, r);
    res.meta = motion.meta;
    motion = std::move(res);
    // Annotations move to the new time base: frame f at time f / fps.
    for (auto& a : out.annotations) {
      a.first = std::clamp<int64_t>(static_cast<int64_t>(std::floor(a.first * ratio)), 0,
                                    std::max<int64_t>(motion.num_frames - 1, 0));
      a.last = std::clamp<int64_t>(static_cast<int64_t>(std::ceil(a.last * ratio)), a.first,
                                   std::max<int64_t>(motion.num_frames - 1, a.first));
    }
  }

  sum.name = motion.meta.name;
  sum.meta = motion.meta;
  sum.markerset = out.markerset.name;
  sum.frames = motion.num_frames;
  sum.fps = motion.fps;
  sum.markers = motion.num_markers();
  sum.missing_fraction = motion.missing_fraction();
  out.motion = std::move(motion);
  return out;
}
}  // namespace

PreparedTrial prepare_motion(Motion motion, const ImportOptions& options, const std::string& file) {
  const std::string where =
      file.empty() ? (motion.meta.source.empty() ? motion.meta.name : motion.meta.source) : file;
  try {
    return prepare_motion_impl(std::move(motion), options, file);
  } catch (...) {
    if (where.empty()) throw;
    rethrow_naming(where);
  }
}

PreparedTrial prepare_file(const std::filesystem::path& file, const ImportOptions& options) {
  const std::string f = file.string();
  try {
    std::string why;
    if (!options.IsValid(&why)) throw InvalidArgument("import options: " + why);
    io::ReadOptions ro;
    ro.format = options.format;
    ro.fps = options.fps;
    ro.unit_mm = options.unit_mm;
    io::Format fmt = options.format == io::Format::kAuto ? io::detect_format(file) : options.format;
    if (io::is_2d_format(fmt))
      throw InvalidArgument("holds 2D keypoints (" + io::format_name(fmt) + "), not 3D motion");
    std::optional<MarkerSet> explicit_set;
    if (!options.markerset.empty()) {
      explicit_set = resolve_markerset(options.markerset);
      if (io::format_spec(fmt).z_up_by_default) {
        ro.up = explicit_set->up == 'x'   ? io::UpAxis::kX
                : explicit_set->up == 'y' ? io::UpAxis::kY
                                          : io::UpAxis::kZ;
      }
    }
    ro.format = fmt;
    io::Warnings warnings;
    Motion m = io::read_motion(file, ro, &warnings);
    if (m.meta.source.empty()) m.meta.source = f;
    if (m.meta.name.empty()) m.meta.name = file.stem().string();
    PreparedTrial p = prepare_motion(std::move(m), options, f);
    p.summary.warnings.insert(p.summary.warnings.begin(), warnings.begin(), warnings.end());
    return p;
  } catch (...) {
    rethrow_naming(f);
  }
}

std::vector<ImportSummary> import_files(Database& db, const std::vector<std::filesystem::path>& files,
                                        const ImportOptions& options, const ImportProgress& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw InvalidArgument("import options: " + why);
  std::vector<ImportSummary> out;
  out.reserve(files.size());
  Database::Transaction tx(db);  // rolls the whole batch back if anything below throws
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string f = files[i].string();
    PreparedTrial p = prepare_file(files[i], options);
    try {
      const int64_t id = db.add_trial(p.motion, p.markerset.name);
      for (auto& a : p.annotations) a.trial = id;
      db.add_annotations(p.annotations);
      p.summary.trial = id;
    } catch (...) {
      rethrow_naming(f);
    }
    out.push_back(std::move(p.summary));
    if (progress) progress(i + 1, files.size(), out.back());
  }
  tx.commit();
  return out;
}

}  // namespace quadmotion::db
