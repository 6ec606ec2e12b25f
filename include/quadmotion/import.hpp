// Importing motion files into the database: read (io), give the trial its metadata (from
// the file name through a template, or from explicit overrides), resolve the marker set,
// fill short gaps, optionally repair left/right label swaps, optionally resample, and add
// the trial. A batch of files is imported in ONE transaction: if any file fails, nothing
// of the batch lands and the database file is left exactly as it was; the error names the
// failing file. The CLI's `quadmotion db import` is a thin front end over import_files().
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "quadmotion/database.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::db {

struct ImportOptions {
  io::Format format = io::Format::kAuto;
  // Built-in marker set name ("horse-vhdc", "horse14", "dog-mann") or a JSON file path;
  // empty = detect the built-in set from the marker names. Its roles must resolve on every
  // motion (the error names the missing roles). An explicit set's `up` axis is passed to
  // the C3D/TRC/CSV readers; BVH and dog joint files keep their format's convention (Y up).
  std::string markerset;
  // File-name template with {subject}, {session}, {label}, {take} placeholders matched
  // against the file stem, e.g. "{subject}_{session}_{label}{take}_kinematics". {take}
  // matches digits only; the others match any non-empty text (shortest first). Empty = none.
  std::string meta_from_name;
  // Overrides applied after the template (empty = keep).
  std::string subject, session, label, take;
  double fps = 0.0;          // frame rate for files without one, or an override; 0 = from the file
  double unit_mm = 0.0;      // length unit of files that state none (BVH, dog joints, CSV); 0 = the format's
  double resample_hz = 0.0;  // resample every trial to this rate (prepare::resample); 0 = no
  double max_gap_seconds = 0.1;  // gaps up to this long are filled (prepare::fill_gaps); 0 = none
  bool fix_swaps = false;        // repair left/right label swaps, recorded as "swap-fix" annotations

  bool IsValid(std::string* error) const;
};

// What happened to one file.
struct ImportSummary {
  std::string file;
  int64_t trial = 0;  // id in the database (0 for prepare_file without a database)
  std::string name, markerset;
  MotionMeta meta;
  int64_t frames = 0;  // stored frames (after resampling)
  double fps = 0.0;    // stored rate
  double source_fps = 0.0;
  int markers = 0;
  std::vector<std::string> warnings;
  int gaps_filled = 0, gaps_left = 0;  // number of gaps (over all markers)
  int64_t samples_filled = 0;
  int swaps_fixed = 0;
  double missing_fraction = 0.0;  // of the stored data
};

// The result of preparing one file: the motion as it would be stored, its marker set and
// the annotations recorded on the way (trial ids left 0).
struct PreparedTrial {
  Motion motion;
  MarkerSet markerset;
  std::vector<Annotation> annotations;
  ImportSummary summary;
};

// Fields recovered from a name by a template; fields the template lacks stay empty.
struct NameFields {
  std::string subject, session, label, take;
};

// Matches `name` (a file stem) against `templ`; false when it does not match. Throws
// InvalidArgument on a template with an unknown or unclosed placeholder.
bool match_name_template(const std::string& templ, const std::string& name, NameFields* fields);

// The marker set named "other": every marker without a role. Imports use it when no built-in
// set fits and none is given, so any motion (humans, OpenSim trials) can be stored and checked
// for gaps and spikes; the quadruped features, cycles and reconstruction need roles and say so
// (trial_markerset throws for a trial stored with it).
MarkerSet other_markerset(const std::vector<std::string>& markers);
// True when no marker of the set has a role (such as other_markerset()).
bool has_no_roles(const MarkerSet& set);

// Reads and prepares one file (everything import_files does except writing).
PreparedTrial prepare_file(const std::filesystem::path& file, const ImportOptions& options);

// Reads `motion` through the same steps (marker set, gaps, swaps, resampling) when it
// comes from somewhere else than a file; `file` only names it in messages.
PreparedTrial prepare_motion(Motion motion, const ImportOptions& options, const std::string& file = "");

// Called after each file: (files done, files total, summary of the last file).
using ImportProgress = std::function<void(size_t done, size_t total, const ImportSummary& last)>;

// Imports every file in one transaction of its own (so no transaction may be open on `db`)
// and returns one summary per file, in order. Throws (and rolls back) on the first failing
// file; the message names that file.
std::vector<ImportSummary> import_files(Database& db, const std::vector<std::filesystem::path>& files,
                                        const ImportOptions& options, const ImportProgress& progress = {});

}  // namespace quadmotion::db
