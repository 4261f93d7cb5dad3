#include "renderer_core.h"

#include <algorithm>
#include <cmath>

namespace h2r::renderer {

bool RendererCore::Due(const WorldState& world) {
  const int64_t period = static_cast<int64_t>(std::llround(1e9 / config_.rate_hz));
  auto [it, fresh] = next_frame_ns_.try_emplace(world.episode_id, 0);
  if (world.sim_time_ns < it->second) return false;
  // Frame times that passed with no world state at all are frames skipped.
  const int64_t missed = (world.sim_time_ns - it->second) / period;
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
