#include "fusion_core.h"

#include <algorithm>

namespace h2r::fusion {

void FusionCore::OnImage(CameraImage image) {
  if (image.camera != "robot") return;
  Frame f;
  f.sim_time_ns = image.sim_time_ns;
  f.world_seq = image.world_seq;
  f.intrinsics = image.intrinsics;
  f.camera_pose = image.camera_pose;
  if (!model_) {
    f.features.status = Status::kNoModel;
  } else if (image.encoding != "rgb8" ||
             image.data.size() != static_cast<size_t>(image.width) * image.height * 3) {
    f.features.status = Status::kNoImage;
    f.features.detail = "frame is not rgb8 of " + std::to_string(image.width) + "x" +
                        std::to_string(image.height) + " (" + image.encoding + ", " +
                        std::to_string(image.data.size()) + " bytes)";
  } else if (config_.features_on_demand) {
    f.pixels_kept = true;
    f.rgb = std::move(image.data);
    f.width = static_cast<int>(image.width);
    f.height = static_cast<int>(image.height);
  } else {
    f.features = model_->Features(image.data.data(), static_cast<int>(image.width),
                                  static_cast<int>(image.height));
  }
  auto& ring = frames_[image.episode_id];
  ring.push_back(std::move(f));
  while (ring.size() > config_.frames_kept) ring.pop_front();
}

const FusionCore::Frame* FusionCore::FrameFor(const std::string& episode, int64_t alert_ns,
                                              bool* may_improve) const {
  *may_improve = true;
  auto it = frames_.find(episode);
  if (it == frames_.end()) return nullptr;
  const auto period_ns = static_cast<int64_t>(config_.frame_period_s * 1e9);
  const int64_t seen_ns =
      alert_ns - static_cast<int64_t>(config_.frames_behind * config_.frame_period_s * 1e9);
  const Frame* best = nullptr;   // the newest at or before seen_ns
  const Frame* early = nullptr;  // else the oldest in (seen_ns, alert_ns]: an alert this early
  for (const Frame& f : it->second) {
    if (f.sim_time_ns <= seen_ns && (!best || f.sim_time_ns > best->sim_time_ns)) best = &f;
    if (f.sim_time_ns > seen_ns) *may_improve = false;  // a later frame came: best is final
    if (f.sim_time_ns > seen_ns && f.sim_time_ns <= alert_ns &&
        (!early || f.sim_time_ns < early->sim_time_ns)) {
      early = &f;
    }
  }
  // A frame within one period of that moment is that moment's own frame.
  if (best && seen_ns - best->sim_time_ns < period_ns) *may_improve = false;
  return best ? best : early;
}

std::optional<AttentionMap> FusionCore::OnEncoding(const ReminderEncoding& encoding,
                                                   int64_t wall_ns) {
  bool may_improve = false;
  const Frame* frame = FrameFor(encoding.episode_id, encoding.sim_time_ns, &may_improve);
  if (may_improve && encoding.status == Status::kOk && model_) {
    pending_.push_back({encoding, wall_ns + static_cast<int64_t>(config_.frame_wait_s * 1e9)});
    return std::nullopt;
  }
  return Fuse(encoding, frame);
}

std::vector<AttentionMap> FusionCore::Poll(int64_t wall_ns) {
  std::vector<AttentionMap> ready;
  std::vector<Pending> still;
  for (Pending& p : pending_) {
    bool may_improve = false;
    const Frame* frame = FrameFor(p.encoding.episode_id, p.encoding.sim_time_ns, &may_improve);
    if (may_improve && wall_ns < p.give_up_wall_ns) {
      still.push_back(std::move(p));
    } else {
      ready.push_back(Fuse(p.encoding, frame));
    }
  }
  pending_ = std::move(still);
  return ready;
}

void FusionCore::Forget(const std::string& episode_id) { frames_.erase(episode_id); }

AttentionMap FusionCore::Fuse(const ReminderEncoding& encoding, const Frame* frame) const {
  AttentionMap m;
  m.episode_id = encoding.episode_id;
  m.sim_time_ns = encoding.sim_time_ns;
  m.reminder_wall_ns = encoding.reminder_wall_ns;
  m.served_by = {encoding.served_by, served_by_};
  m.model_version = model_ ? model_->Version() : "none";
  if (frame) {
    m.image_sim_time_ns = frame->sim_time_ns;
    m.image_world_seq = frame->world_seq;
    m.intrinsics = frame->intrinsics;
    m.camera_pose = frame->camera_pose;
  }
  // A bad reminder, no model or no frame: say so, attend nowhere.
  if (encoding.status != Status::kOk) {
    m.status = encoding.status;
    m.status_detail = "reminder not usable: " + encoding.status_detail;
    return m;
  }
  if (!model_) {
    m.status = Status::kNoModel;
    m.status_detail = "no model loaded";
    return m;
  }
  if (!frame) {
    m.status = Status::kNoImage;
    m.status_detail = "no camera frame at or before the alert";
    return m;
  }
  model::Encoding enc;
  enc.status = encoding.status;
  enc.tokens = encoding.tokens;
  enc.question = encoding.question;
  // A frame kept as pixels gets its features now: the same call on the same pixels as on arrival.
  model::RegionFeatures on_demand;
  if (frame->pixels_kept) {
    on_demand = model_->Features(frame->rgb.data(), frame->width, frame->height);
  }
  const model::Fusion f = model_->Fuse(enc, frame->pixels_kept ? on_demand : frame->features);
  m.status = f.status;
  m.status_detail = f.detail;
  m.grid_cols = static_cast<uint32_t>(f.grid_cols);
  m.grid_rows = static_cast<uint32_t>(f.grid_rows);
  m.attention1 = f.attention1;
  m.attention2 = f.attention2;
  m.peak_cell = f.peak_cell;
  m.mistake_probs = f.mistake_probs;
  m.correction_probs = f.correction_probs;
  m.fused = f.fused;
  m.argument_probs = f.argument_probs;
  m.target_attention = f.target_attention;
  return m;
}

}  // namespace h2r::fusion
