// The demo's video step: a few seconds of a rendered synthetic trot, tracked from one key frame
// per role (the first frame where its marker is visible); the overlay video and one overlay frame go into the
// figures, the tracking accuracy against the renderer's ground truth into the headline.
#include <fmt/format.h>

#include "demo.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::cli {

void demo_step_video(DemoContext& ctx) {
  video::RenderOptions ro;  // 640x360, 30 fps, motion blur from 4 sub-frames
  synth::SynthOptions so = ctx.db_options;
  so.markerset = "horse-vhdc";
  const double seconds = 4.0;
  const Motion motion = synth::video_motion(so, 0, synth::Gait::kTrot, 1, seconds, ro);
  const auto video_path = ctx.figures / "video_trot.mp4";
  const video::GroundTruth truth = video::render_video(motion, ro, video_path);
  const auto keys = truth.first_keyframes();  // one key frame per role
  video::TrackIO io;
  io.preview = ctx.figures / "video_trot_overlay.mp4";
  io.preview_png = ctx.figures / "video_trot_overlay.png";
  io.preview_png_frame = truth.frames / 2;
  const video::TrackResult res = video::track_video(video_path, {}, keys, io);
  io::write_dlc_csv(res.roles, ctx.figures / "video_trot_tracks.csv");
  const video::TrackingScore score = video::score_tracks(res.roles, truth);

  const std::string exp = "video tracking (synthetic trot, 640x360)";
  ctx.add_headline(exp, "visible marker positions tracked within 2 px",
                   fmt::format("{:.1f}% ({}/{})", 100 * score.within_fraction, score.within, score.visible));
  ctx.add_headline(exp, "ID switches (against ground truth)", fmt::format("{}", score.id_switches));
  ctx.add_headline(exp, "tracking speed", fmt::format("{:.0f} frames/s", res.summary.frames_per_second));

  auto& html = *ctx.html;
  html.add_heading("Video: marker tracking");
  html.add_paragraph(fmt::format(
      "A {:g} s synthetic trot rendered by a side-view pinhole camera on the horse's {} (fx = {:.0f} px, "
      "{}x{}, {:g} fps, motion blur from "
      "{} sub-frames, sensor noise, {} legs occluded by the {} ones nearer the camera), then tracked: "
      "bright-blob detection, "
      "pyramidal Lucas-Kanade prediction, gated Hungarian assignment, coasting through "
      "occlusions; after labelling, a role whose track ends continues on the track that picks "
      "its marker up, and fore/hind hooves found out of order exchange tracks. One key "
      "frame per role names the seven roles. {:.1f}% of the {} visible marker positions are within 2 px "
      "of the truth (mean "
      "error {:.2f} px), {} ID switches, {} ambiguous associations, {} re-acquisitions after "
      "occlusions. Files: "
      "video_trot.mp4 (input), video_trot_overlay.mp4 (tracks drawn), video_trot_tracks.csv "
      "(DeepLabCut layout).",
      seconds, ro.camera_left ? "left (near side)" : "right (off side)", truth.camera.intrinsics.fx, ro.width,
      ro.height, ro.fps, ro.subframes, ro.camera_left ? "right" : "left", ro.camera_left ? "left" : "right",
      100 * score.within_fraction, score.visible, score.mean_error_px, score.id_switches,
      res.summary.ambiguous, res.summary.reacquired));
  report::Table t;
  t.title = "Tracking per role";
  t.header = {"role", "visible", "within 2 px", "mean error (px)", "ID switches"};
  for (const auto& [role, rs] : score.roles)
    t.rows.push_back({role, std::to_string(rs.visible), std::to_string(rs.within),
                      fmt::format("{:.2f}", rs.mean_error_px), std::to_string(rs.id_switches)});
  html.add_table(t);
  html.add_figure(
      ctx.figure_ref("video_trot_overlay", ".png"),
      fmt::format("Overlay of frame {}: role tracks (coloured, labelled; thin circle = coasting) and "
                  "their trails; grey circles are unlabelled tracks.",
                  io.preview_png_frame));
}

}  // namespace quadmotion::cli
