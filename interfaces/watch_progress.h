// WatchProgress, the C++ mirror of h2r.idl's type of that name (as messages.h mirrors the rest):
// a watcher's promise that keeps the simulator in lockstep with it (h2r study --lockstep). Only
// the simulator, the simulated panel's edge and the topic table use it, so it lives apart from
// messages.h.
#pragma once

#include <cstdint>
#include <string>

namespace h2r {

struct WatchProgress {
  std::string episode_id;
  int64_t sim_time_ns = -1;
  int64_t quiet_until_sim_ns = -1;  // -1: the watcher will not speak again in this episode
  uint32_t reminders_sent = 0;
  std::string watcher;
};

}  // namespace h2r
