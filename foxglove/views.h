// Foxglove views of the h2r topics: what Foxglove's own panels show with no extension.
//
//   h2r/CameraImage  (camera C)  -> foxglove/camera/C          foxglove::CompressedImage (JPEG)
//   h2r/WorldState               -> foxglove/scene             foxglove::SceneUpdate
//   h2r/AttentionMap             -> foxglove/attention/second  foxglove::CompressedImage
//                                   foxglove/attention/target  foxglove::CompressedImage
//
// The scene: every object as a box of its extents in its body's colour, every place as a
// translucent box with its name, the arm's links as spheres joined by a line, the end effector
// as an arrow; frame "world" (the simulator's frame, z up). The attention views: the second
// attention layer's heat (and the target layer's) laid over the very frame the fusion used
// (the robot camera frame with AttentionMap.image_world_seq), as the paper's figures show it.
// Trust and latency need no view: h2r/TrustEstimate.mean, h2r/TrustReport.level and
// h2r/EpisodeOutcome.latency_ms are plain numbers Foxglove's Plot panel plots as they are.
//
// A pure core: messages in, encoded messages out; no bus, no clock. The recorder writes its
// output into every recording; `h2r bridge` serves it live. Stamps are sim time.
#pragma once

#include <cstdint>
#include <deque>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "messages.h"

namespace h2r::foxglove {

/// The schema (interfaces/foxglove.idl, compiled in) every foxglove channel carries.
std::string_view IdlText();

inline constexpr const char* kCompressedImage = "foxglove::CompressedImage";
inline constexpr const char* kSceneUpdate = "foxglove::SceneUpdate";
inline constexpr const char* kSceneTopic = "foxglove/scene";
inline constexpr const char* kAttentionSecondTopic = "foxglove/attention/second";
inline constexpr const char* kAttentionTargetTopic = "foxglove/attention/target";
/// "foxglove/camera/" + the CameraImage's camera name.
std::string CameraTopic(std::string_view camera);

/// One derived message: its topic, schema name and CDR bytes (XCDR1, as foxglove.idl says).
struct ViewMessage {
  std::string topic;
  const char* schema = kCompressedImage;
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::vector<uint8_t> cdr;
};

struct ViewsConfig {
  int jpeg_quality = 80;        ///< for rgb8 frames (JPEG frames pass through as they are)
  double scene_rate_hz = 10.0;  ///< scene updates per second of sim time, per episode
  /// Robot frames kept per episode for the attention views. The attention map names the frame
  /// it used and arrives after the path's latency; at a real-time factor of 5 a loaded machine
  /// saw 16 frames go by first (the view was missing), so 48 (about 11 MB at 320 x 240).
  size_t frames_kept = 48;
  double heat_opacity = 0.55;   ///< of the heat map over the frame
};

class Views final {
 public:
  explicit Views(const ViewsConfig& config = {}) : config_(config) {}

  /// The camera's view; also keeps robot frames for OnAttentionMap. Empty for an image it
  /// cannot read (an unknown encoding, a size that does not match).
  std::vector<ViewMessage> OnCameraImage(const CameraImage& image);
  /// The scene, at most scene_rate_hz per episode (the first state of an episode always).
  std::vector<ViewMessage> OnWorldState(const WorldState& world);
  /// False when OnWorldState would make nothing of a state of this episode and stamp (and
  /// change nothing): the caller need not decode it (the recorder reads the stamp from the CDR).
  bool SceneDue(std::string_view episode_id, int64_t sim_time_ns) const;
  /// The two attention views, when the frame the fusion used is still kept and the map is sound.
  /// A map that comes before its frame (they travel on different topics) waits for the frame:
  /// OnCameraImage then returns its views too.
  std::vector<ViewMessage> OnAttentionMap(const AttentionMap& map);
  /// Drops the frames kept for an episode (call on its EpisodeOutcome). Its scene schedule is
  /// kept (among the last kSceneClocksKept episodes'), so that states after the outcome follow
  /// the same schedule: the same messages always give the same views, live or replayed.
  void Forget(const std::string& episode_id);

  /// Attention maps whose frame was no longer (or never) kept (one still waiting at Forget too).
  uint64_t attention_without_frame() const { return attention_without_frame_; }

 private:
  struct Frame {
    std::string episode_id;
    uint64_t world_seq = 0;
    int64_t sim_time_ns = 0;
    uint32_t width = 0, height = 0;
    std::vector<uint8_t> rgb;  // width * height * 3
  };
  struct SceneClock {
    std::string episode_id;
    int64_t next_ns = 0;
  };

  static constexpr size_t kSceneClocksKept = 1024;

  std::vector<ViewMessage> AttentionViews(const AttentionMap& map, const Frame& frame) const;

  ViewsConfig config_;
  std::deque<Frame> frames_;  // newest last, at most frames_kept per episode
  std::vector<AttentionMap> waiting_;  // maps whose frame has not come yet
  std::vector<SceneClock> scene_clocks_;
  uint64_t attention_without_frame_ = 0;
};

/// Encodes a foxglove::CompressedImage.
std::vector<uint8_t> EncodeCompressedImage(int64_t sim_time_ns, std::string_view frame_id,
                                           std::span<const uint8_t> data, std::string_view format);
/// Encodes the foxglove::SceneUpdate of a world state (see the header comment).
std::vector<uint8_t> EncodeSceneUpdate(const WorldState& world);

}  // namespace h2r::foxglove
