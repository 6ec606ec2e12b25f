// Synthetic quadruped (horse) motion: a generator of physically plausible marker
// trajectories for six gaits, with ground truth, and the measurements that check it.
//
// The generator builds each trial from a stride schedule (per-stride period, per-hoof
// strike and lift-off times from the gait's duty factors and limb phase offsets, with
// stride-to-stride variability) and a subject's morphology (withers height 1.35-1.75 m and
// body, limb, neck and head lengths drawn from a seed). Hooves stand still on the ground
// (or move with the treadmill belt) during stance and travel on an arc during swing; the
// trunk bounces with the stance phases of the limbs (two vertical oscillations per stride
// in trot and pace, one in canter and gallop, inverted-pendulum vaulting in walk); the
// neck and head nod with the forelimbs. Everything is deterministic for a seed (own PRNG,
// no std::*_distribution). Units mm and s, Z up, the horse faces +X, left is +Y; on the
// treadmill the belt moves hooves toward -X during stance.
//
// Ground truth goes with each trial as annotations (source "synth"): "class" (gait over
// the trial), "contact" (per hoof stance, label lf|rf|lh|rh), "strike" (first == last)
// and "cycle" (label "lf", one left-fore strike to the frame before the next).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "quadmotion/database.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion {
class Progress;
}
namespace quadmotion::video {
struct RenderOptions;
}

namespace quadmotion::synth {

enum class Gait { kWalk, kTrot, kPace, kCanter, kGallop, kTolt };

// "walk", "trot", "pace", "canter", "gallop" (transverse), "tolt".
std::string gait_name(Gait g);
// Accepts the names above and "tölt"; throws InvalidArgument naming the known gaits.
Gait parse_gait(const std::string& name);
std::vector<Gait> all_gaits();

// Hoof order everywhere in this module: LF, RF, LH, RH (as quadmotion::kHoofRoles).
inline constexpr std::array<const char*, 4> kHoofLabels = {"lf", "rf", "lh", "rh"};

// The nominal footfall pattern of a gait. Phases are the strike times of each hoof as a
// fraction of the stride, relative to the left hind strike (LH = 0); duty factors are the
// stance fractions. Speed and stride frequency are dimensionless (Froude number
// v^2 / (g h) and f sqrt(h / g), h = withers height), so they scale with the animal's size
// the way Alexander and Jayes' dynamic similarity predicts.
struct GaitPattern {
  std::array<double, 4> phase{};  // LF, RF, LH, RH
  std::array<double, 4> duty{};
  double froude = 0;             // v^2 / (g h)
  double frequency_hat = 0;      // f * sqrt(h / g)
  std::array<double, 2> lift{};  // swing lift height of fore and hind hooves, fraction of h
  double bounce = 0;             // trunk vertical excursion per stance, fraction of h
  bool vaulting = false;         // walk: trunk highest at mid-stance (inverted pendulum)
  double nod_deg = 0;            // neck nod per fore stance, degrees
};
const GaitPattern& gait_pattern(Gait g);

// One animal's body. Lengths in mm.
struct Subject {
  std::string name;            // "H1", ...
  double withers_height = 0;   // height of the withers marker above the floor
  double body_length = 0;      // withers to sacrum, horizontal
  double sacrum_drop = 0;      // withers height minus sacrum height
  double fore_reach = 0;       // mean fore hoof position ahead of the withers
  double hind_reach = 0;       // mean hind hoof position behind the sacrum (>0 = behind)
  double fore_half_width = 0;  // lateral offset of the fore hoof markers from the midline
  double hind_half_width = 0;
  double neck_length = 0;         // neck base to poll
  double neck_angle_deg = 0;      // resting neck angle above horizontal
  double head_length = 0;         // poll to muzzle
  double head_angle_deg = 0;      // resting head angle below horizontal
  double hoof_marker_height = 0;  // hoof marker above the floor in stance
  double action = 1;              // scales hoof lift (high-stepping vs flat movers)
  double tempo = 1;               // scales stride frequency (quick vs slow movers)
};

// The `index`-th animal (0-based) of a database seeded with `seed`. Withers heights of
// the first n animals are stratified over 1.35-1.75 m, so five horses are five bodies.
Subject make_subject(uint64_t seed, int index, int count = 5);

struct SynthOptions {
  int horses = 5;
  std::vector<Gait> gaits = {Gait::kWalk, Gait::kTrot};
  int trials = 3;         // trials per horse and gait
  double seconds = 10.0;  // duration of each trial
  double fps = 120.0;
  uint64_t seed = 1;
  std::string markerset = "horse14";  // or "horse-vhdc"
  double noise_mm = 0.0;              // standard deviation of the measurement noise per coordinate
  double gaps = 0.0;                  // fraction of marker samples missing, in runs of 0.05-0.3 s
  bool overground = false;            // forward travel instead of a treadmill
  double curve_radius_m = 0.0;        // overground path radius (0 = straight), turning left
  std::string session = "S1";

  bool IsValid(std::string* error) const;
  int64_t frames_per_trial() const;
  int64_t total_trials() const { return static_cast<int64_t>(horses) * gaits.size() * trials; }
  int64_t total_frames() const { return total_trials() * frames_per_trial(); }
};

// Marker names generated for a marker set ("horse14" or "horse-vhdc").
std::vector<std::string> marker_names(const std::string& markerset);
// Marker pairs to draw a stick figure of that marker set: head, neck chain, back, and each
// leg from the withers or sacrum to its hoof.
std::vector<std::pair<std::string, std::string>> stick_edges(const std::string& markerset);

struct SynthTrial {
  Motion motion;                        // meta: name H1_walk_1, subject, session, label, take
  std::vector<Annotation> annotations;  // trial id 0; the caller sets it after add_trial
  Subject subject;
  double speed_mm_s = 0;           // belt or travel speed
  double stride_frequency_hz = 0;  // nominal (mean over the trial's strides)
};

// Generates one trial: animal `horse` (0-based), `gait`, trial number `take` (1-based).
// Throws InvalidArgument when the options are invalid.
SynthTrial generate_trial(const SynthOptions& options, int horse, Gait gait, int take);
// The same into `out`, reusing its buffers (same result as the by-value form, whatever `out`
// held before); the streaming writer passes stored trials back in to avoid reallocating.
void generate_trial(const SynthOptions& options, int horse, Gait gait, int take, SynthTrial& out);
// A trial to film with video::render_video: generate_trial at options.motion_fps() for
// `seconds` (the rest of synth_options as given). Throws InvalidArgument on bad options.
Motion video_motion(const SynthOptions& synth_options, int horse, Gait gait, int take, double seconds,
                    const video::RenderOptions& options);

struct SynthSummary {
  int64_t trials = 0;
  int64_t frames = 0;
  double seconds = 0;            // wall time of generation plus storage
  double generate_seconds = 0;   // busy time of the generating thread (runs beside storage)
  double frames_per_second = 0;  // frames / seconds
  double cpu_seconds = 0;        // process CPU time spent (all threads), for loaded machines
  double frames_per_cpu_second = 0;
  std::string to_json() const;
};

// Streams the whole synthetic database into `db` in one transaction, one trial at a time
// (memory independent of the database size; one worker thread generates while the calling
// thread stores, and only the calling thread touches `db`), and records the options as database meta
// ("synth.seed", "synth.options"). `progress` (optional) counts frames.
SynthSummary write_database(const SynthOptions& options, Database& db, Progress* progress = nullptr);

// Creates `path` and fills it. Writes to a temporary file beside it and renames it into
// place at the end, so a failure leaves no half-written database and an existing file is
// kept until the new one is complete. Throws DatabaseError if `path` exists and !overwrite.
SynthSummary create_database(const SynthOptions& options, const std::filesystem::path& path,
                             bool overwrite = false, bool show_progress = true);

// ---- measurements from marker trajectories alone (no generator state) ----

struct GaitMeasureOptions {
  double height_tolerance_mm = 10.0;             // stance: hoof within this of its floor height ...
  double speed_tolerance = 0.25;                 // ... and its speed within this fraction of the belt speed
  double min_speed_tolerance_mm_s = 150.0;       // (or of this absolute speed, whichever is larger)
  double vertical_speed_tolerance_mm_s = 200.0;  // ... and hardly moving vertically
  int min_run_frames = 3;                        // shorter stance or swing runs are merged away
  bool IsValid(std::string* error) const;
};

struct HoofContacts {
  std::vector<std::pair<int64_t, int64_t>> stances;  // [first, last] frames
  std::vector<int64_t> strikes;                      // first frames of stances not at frame 0
};

struct GaitMeasurement {
  std::array<HoofContacts, 4> contacts;  // LF, RF, LH, RH
  std::array<double, 4> duty{};          // stance frames / frames
  std::array<double, 4> phase{};         // mean strike phase relative to LH (0..1)
  double suspension = 0;                 // fraction of frames with no hoof in stance
  double stride_frequency_hz = 0;        // 1 / median LH stride duration
  double stride_length_mm = 0;           // belt or travel speed / stride frequency
  double speed_mm_s = 0;                 // belt speed (treadmill) or travel speed
  std::array<double, 4> lift_mm{};       // median over swings of peak hoof height above floor
  double head_amplitude_mm = 0;          // median over LH strides of head height range
  double withers_amplitude_mm = 0;       // same for the withers
  int strides = 0;                       // complete LH strides
};

// Measures contacts, duty factors, phase offsets and amplitudes of one motion. `hooves`
// are the marker indices of LF, RF, LH, RH; `head` the head marker(s), averaged; `withers`
// the withers marker (or -1). Works on treadmill and overground data (speed estimated from
// the hooves near the floor) and tolerates NaN gaps.
GaitMeasurement measure_gait(const Motion& motion, const std::array<int, 4>& hooves,
                             const std::vector<int>& head, int withers,
                             const GaitMeasureOptions& options = {});
// The same with the marker indices found by name (horse14 or horse-vhdc names).
GaitMeasurement measure_gait(const Motion& motion, const GaitMeasureOptions& options = {});

}  // namespace quadmotion::synth
