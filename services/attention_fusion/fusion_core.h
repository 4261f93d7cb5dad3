// h2r-attention-fusion's core: the reminder's question laid over the camera frame of the
// alert moment with the two stacked attention layers.
//
// Reads:  CameraImage (robot camera; region features computed on arrival, ahead of any
//         alert, or with features_on_demand only for the frame an alert picks),
//         ReminderEncoding, EpisodeOutcome (forget the episode).
// Writes: AttentionMap (both attention layers, peak cell, mistake-type and correction
//         distributions, fused vector, the camera of the frame used).
#pragma once

#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "messages.h"
#include "model/model.h"

namespace h2r::fusion {

// How long before the alert the frame the person saw was shown: two frames at 15 Hz, the most the
// renderer may trail the simulator (camera_frames_ahead = 2). At another frame rate
// (--camera-rate) frames_behind is set to keep this lag.
inline constexpr double kDisplayLagS = 2.0 / 15;

struct Config {
  size_t frames_kept = 24;          // per episode: the newest frames, with their features
  double frame_wait_s = 0.25;       // wall time to wait for the alert's frame to arrive
  double frame_period_s = 1.0 / 15; // the renderer's frame period (sim time)
  // The alert's frame is the one the person saw when typing: the newest frame at or before
  // frames_behind periods before the alert (a display lag as long as the renderer may trail
  // the simulator, camera_frames_ahead = 2), so it has almost always arrived and the choice
  // does not depend on delivery timing. Only when it has not does the fusion wait, up to
  // frame_wait_s, for it.
  double frames_behind = 2;
  // Keep each frame's pixels and compute its region features only when an alert picks it
  // (lockstep, where the path's wall-clock latency decides nothing; the map is the same bit for
  // bit), instead of on arrival for every frame (real time: the alert need not wait for them).
  bool features_on_demand = false;
};

class FusionCore final {
 public:
  FusionCore(const model::Model* model, std::string served_by, Config config = {})
      : model_(model), served_by_(std::move(served_by)), config_(config) {}

  // Moved in where it can: with features_on_demand the frame's pixels are kept.
  void OnImage(CameraImage image);
  // Returns the attention map now, or nullopt when the alert's frame is still due (then
  // Poll() returns it once the frame arrives or the wait ends).
  std::optional<AttentionMap> OnEncoding(const ReminderEncoding& encoding, int64_t wall_ns);
  std::vector<AttentionMap> Poll(int64_t wall_ns);
  void Forget(const std::string& episode_id);

 private:
  struct Frame {
    int64_t sim_time_ns = 0;
    uint64_t world_seq = 0;
    CameraIntrinsics intrinsics;
    Pose camera_pose;
    model::RegionFeatures features;  // unless pixels_kept
    bool pixels_kept = false;        // features_on_demand: computed from `rgb` when picked
    std::vector<uint8_t> rgb;        // rgb8, width x height
    int width = 0, height = 0;
  };
  struct Pending {
    ReminderEncoding encoding;
    int64_t give_up_wall_ns;
  };
  // The alert's frame (see Config::frames_behind), and whether a better one may still come.
  const Frame* FrameFor(const std::string& episode, int64_t alert_ns, bool* may_improve) const;
  AttentionMap Fuse(const ReminderEncoding& encoding, const Frame* frame) const;

  const model::Model* model_;
  std::string served_by_;
  Config config_;
  std::map<std::string, std::deque<Frame>> frames_;
  std::vector<Pending> pending_;
};

}  // namespace h2r::fusion
