#include "raw_frames.h"

#include "corrector_core.h"

namespace h2r::corrector {

void RawFrames::Add(std::string_view episode_id, int64_t sim_time_ns, uint64_t world_seq,
                    std::vector<uint8_t> cdr) {
  auto it = frames_.find(episode_id);
  if (it == frames_.end()) it = frames_.emplace(std::string(episode_id), std::deque<Frame>()).first;
  auto& frames = it->second;
  // As CorrectorCore::OnImage: an older frame starts the history afresh (a restarted episode);
  // frames more than kHistoryNs older than the newest go, the newest always stays.
  if (!frames.empty() && sim_time_ns < frames.back().sim_time_ns) frames.clear();
  frames.push_back({sim_time_ns, world_seq, std::move(cdr)});
  while (frames.size() > 1 &&
         frames.front().sim_time_ns < sim_time_ns - CorrectorCore::kHistoryNs) {
    frames.pop_front();
  }
}

std::optional<std::vector<uint8_t>> RawFrames::Take(const std::string& episode_id,
                                                    int64_t sim_time_ns, uint64_t world_seq) {
  const auto it = frames_.find(episode_id);
  if (it == frames_.end()) return std::nullopt;
  // The last match, as CorrectorCore::Decide picks it.
  for (auto f = it->second.rbegin(); f != it->second.rend(); ++f) {
    if (f->sim_time_ns == sim_time_ns && f->world_seq == world_seq) {
      std::vector<uint8_t> cdr = std::move(f->cdr);
      it->second.erase(std::next(f).base());
      return cdr;
    }
  }
  return std::nullopt;
}

}  // namespace h2r::corrector
