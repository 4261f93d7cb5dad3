// The robot camera's frames of the last seconds per episode as the CDR bytes they came in,
// so that the corrector decodes the one frame an attention map names instead of every 230 KB
// frame on arrival. Kept by the rule CorrectorCore keeps decoded frames by (the last
// CorrectorCore::kHistoryNs of sim time; an older frame starts the episode afresh), so that a
// frame the core would have held is here.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace h2r::corrector {

class RawFrames final {
 public:
  // `cdr` is a robot-camera CameraImage; the stamp and world_seq are its own (bus/cdr_peek.h).
  void Add(std::string_view episode_id, int64_t sim_time_ns, uint64_t world_seq,
           std::vector<uint8_t> cdr);
  // Takes out the frame of that stamp and world_seq, if it is kept.
  std::optional<std::vector<uint8_t>> Take(const std::string& episode_id, int64_t sim_time_ns,
                                           uint64_t world_seq);
  void Forget(const std::string& episode_id) { frames_.erase(episode_id); }
  size_t size(const std::string& episode_id) const {
    const auto it = frames_.find(episode_id);
    return it == frames_.end() ? 0 : it->second.size();
  }

 private:
  struct Frame {
    int64_t sim_time_ns = 0;
    uint64_t world_seq = 0;
    std::vector<uint8_t> cdr;
  };
  std::map<std::string, std::deque<Frame>, std::less<>> frames_;  // by episode, in sim-time order
};

}  // namespace h2r::corrector
