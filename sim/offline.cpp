#include "sim/offline.h"

#include <chrono>
#include <algorithm>
#include <cmath>

namespace h2r::sim {

OfflineResult RunOffline(const EpisodeConfig& config, bool oracle_correction,
                         double check_period_s, double correct_at_s) {
  OfflineResult r;
  const auto wall0 = std::chrono::steady_clock::now();
  Episode episode(config);
  const int64_t check_every =
      std::max<int64_t>(1, std::llround(check_period_s / config.physics_dt_s));
  int64_t tick = 0;
  bool corrected = false;
  while (!episode.done()) {
    episode.Step();
    ++tick;
    if (r.visible_at_s < 0 && tick % check_every == 0 &&
        MistakeVisible(episode.layout(), episode.State())) {
      r.visible_at_s = episode.sim_time_s();
    }
    const bool due = correct_at_s >= 0
                         ? episode.sim_time_s() >= correct_at_s - 1e-9
                         : r.visible_at_s >= 0 &&
                               episode.sim_time_s() >= r.visible_at_s + kOracleReactionTimeS;
    if (oracle_correction && !corrected && due) {
      corrected = true;
      episode.Pause();
      r.correction = RightCorrection(episode.layout(), config.mistake);
      std::string why;
      r.correction_applied = episode.ApplyCorrection(r.correction, &why);
      r.correction_error = why;
      r.corrected_at_s = episode.sim_time_s();
    }
  }
  const Outcome o = episode.outcome();
  r.success = o.success;
  r.reason = o.reason;
  r.detail = o.detail;
  r.sim_time_s = episode.sim_time_s();
  r.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  r.real_time_factor = r.wall_time_s > 0 ? r.sim_time_s / r.wall_time_s : 0;
  return r;
}

std::optional<WorldState> StateAfterMistake(const EpisodeConfig& config, double reaction_s,
                                            double check_period_s) {
  Episode episode(config);
  const int64_t check_every =
      std::max<int64_t>(1, std::llround(check_period_s / config.physics_dt_s));
  double visible = -1;
  for (int64_t tick = 1; !episode.done(); ++tick) {
    episode.Step();
    if (tick % check_every) continue;
    WorldState w = episode.State();
    if (visible < 0 && MistakeVisible(episode.layout(), w)) visible = episode.sim_time_s();
    if (visible >= 0 && episode.sim_time_s() >= visible + reaction_s) return w;
  }
  return std::nullopt;
}

}  // namespace h2r::sim
