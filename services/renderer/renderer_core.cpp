#include "renderer_core.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace h2r::renderer {

bool ParseShard(const std::string& text, int* shard, int* shards, std::string* error) {
  int k = -1, n = -1;
  char slash = 0;
  std::istringstream in(text);
  if (!(in >> k >> slash >> n) || slash != '/' || !in.eof() || n < 1 || n > 64 || k < 0 ||
      k >= n) {
    *error = "--shard must be K/N with 0 <= K < N <= 64 (got '" + text + "')";
    return false;
  }
  *shard = k;
  *shards = n;
  return true;
}

bool RendererCore::Mine(std::string_view episode_id) const {
  if (config_.shards <= 1) return true;
  uint64_t h = 1469598103934665603ull;  // FNV-1a, 64 bits
  for (const char c : episode_id) {
    h ^= static_cast<uint8_t>(c);
    h *= 1099511628211ull;
  }
  return static_cast<int>(h % static_cast<uint64_t>(config_.shards)) == config_.shard;
}

bool RendererCore::Due(std::string_view episode_id, int64_t sim_time_ns) {
  if (!Mine(episode_id)) return false;
  const int64_t period = static_cast<int64_t>(std::llround(1e9 / config_.rate_hz));
  auto it = next_frame_ns_.find(episode_id);
  const bool fresh = it == next_frame_ns_.end();
  if (fresh) it = next_frame_ns_.emplace(std::string(episode_id), 0).first;
  if (sim_time_ns < it->second) return false;
  // Frame times that passed with no world state at all are frames skipped.
  const int64_t missed = (sim_time_ns - it->second) / period;
  if (!fresh && missed > 0) skipped_ += static_cast<uint64_t>(missed);
  it->second += (missed + 1) * period;
  ++frames_;
  return true;
}

void RendererCore::Forget(const std::string& episode_id) {
  if (std::find(ended_.begin(), ended_.end(), episode_id) != ended_.end()) return;
  ended_.push_back(episode_id);
  while (ended_.size() > kEndedKept) {
    next_frame_ns_.erase(ended_.front());
    ended_.pop_front();
  }
}

CameraImage RendererCore::MakeImage(const WorldState& world, const render::Frame& frame,
                                    const std::string& camera) const {
  CameraImage img;
  img.episode_id = world.episode_id;
  img.sim_time_ns = world.sim_time_ns;
  img.world_seq = world.seq;
  img.camera = camera;
  img.width = static_cast<uint32_t>(frame.width);
  img.height = static_cast<uint32_t>(frame.height);
  img.intrinsics = frame.camera.intrinsics;
  img.camera_pose = frame.camera.pose;
  if (config_.encoding == "jpeg") {
    img.encoding = "jpeg";
    img.data = render::EncodeImage(frame, ".jpg", config_.jpeg_quality);
  } else {
    img.encoding = "rgb8";
    img.step = static_cast<uint32_t>(frame.width * 3);
    img.data = frame.rgb;
  }
  return img;
}

SegmentationImage RendererCore::MakeLabels(const WorldState& world,
                                           const render::Frame& frame) const {
  SegmentationImage seg;
  seg.episode_id = world.episode_id;
  seg.sim_time_ns = world.sim_time_ns;
  seg.world_seq = world.seq;
  seg.camera = "robot";
  seg.width = static_cast<uint32_t>(frame.width);
  seg.height = static_cast<uint32_t>(frame.height);
  seg.labels = frame.labels;
  // label_names[i] names label i: 0 is the background.
  seg.label_names.assign(1, "background");
  for (const BodyState& b : world.bodies) {
    if (b.label >= seg.label_names.size()) seg.label_names.resize(b.label + 1);
    if (b.label > 0) seg.label_names[b.label] = b.name;
  }
  return seg;
}

}  // namespace h2r::renderer
