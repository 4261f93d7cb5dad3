// h2r-renderer's core: which world states become camera frames, and the messages that carry
// them. Rendering itself is sim/render's; this decides and packages, with no DDS and no GL.
//
// Reads:  WorldState, EpisodeOutcome (forget a finished episode).
// Writes: CameraImage (robot camera, and the observer camera when asked),
//         SegmentationImage when asked (per-pixel labels of the robot camera: scoring and training
//         only, and read by no service).
// The simulator reads the robot camera's CameraImage stamps to stay at most a couple of frames
// ahead of this renderer (SimulatorCore flow control), so at the default rate no frame time
// passes without a world state and skipped() stays 0; it counts what is skipped regardless.
#pragma once

#include <deque>
#include <map>
#include <string>
#include <string_view>

#include "messages.h"
#include "sim/render/renderer.h"

namespace h2r::renderer {

struct Config {
  double rate_hz = 15.0;      // frames per second of sim time
  int width = 320;            // robot camera size
  int height = 240;
  std::string encoding = "rgb8";  // "rgb8" or "jpeg"
  int jpeg_quality = 90;
  // Publish SegmentationImage with every robot frame: labels for training and scoring, which
  // no service reads; on, they cost a lockstep study 2-4 % of its CPU (docs/results.md).
  bool segmentation = false;
  bool observer = false;      // also publish the observer camera ("observer")
  // Several renderers share the episodes (h2r study --simulators N, or a manifest's
  // `--shard K/N`): this one draws the episodes whose id hashes to shard `shard` of `shards`.
  int shard = 0;
  int shards = 1;
};

// "K/N" (0 <= K < N <= 64) into shard and shards; false, with why, otherwise.
bool ParseShard(const std::string& text, int* shard, int* shards, std::string* error);

class RendererCore final {
 public:
  explicit RendererCore(Config config) : config_(std::move(config)) {}

  // True when `world` is the first state at or past the episode's next frame time. Counts
  // frames skipped when states arrive with gaps (a frame time passed with no state).
  bool Due(const WorldState& world) { return Due(world.episode_id, world.sim_time_ns); }
  bool Due(std::string_view episode_id, int64_t sim_time_ns);
  // Whether this renderer's shard draws the episode (always, with one shard). The same on
  // every machine: a fixed hash of the id.
  bool Mine(std::string_view episode_id) const;
  // The episode has ended (its outcome came). Its frame clock is kept a while longer: its last
  // world states may still be on their way (they travel on another topic than the outcome), and
  // they must be drawn as they would have been had they come first. The clocks of the
  // kEndedKept episodes that ended last are kept.
  void Forget(const std::string& episode_id);
  static constexpr size_t kEndedKept = 64;

  CameraImage MakeImage(const WorldState& world, const render::Frame& frame,
                        const std::string& camera) const;
  SegmentationImage MakeLabels(const WorldState& world, const render::Frame& frame) const;

  uint64_t frames() const { return frames_; }
  uint64_t skipped() const { return skipped_; }
  const Config& config() const { return config_; }

 private:
  Config config_;
  std::map<std::string, int64_t, std::less<>> next_frame_ns_;
  std::deque<std::string> ended_;  // episodes whose outcome came, oldest first
  uint64_t frames_ = 0;
  uint64_t skipped_ = 0;
};

}  // namespace h2r::renderer
