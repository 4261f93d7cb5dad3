// h2r-simulator's core: runs episodes of the sim library for the study, one step function
// per input, no DDS and no clock (wall times come in as arguments).
//
// Reads:  EpisodeRequest (start an episode), Reminder (the human interrupts: pause),
//         CorrectionCommand (apply the fix, resume).
// Writes: WorldState (at world_rate_hz of sim time), EpisodeStatus (every phase change),
//         EpisodeOutcome (once per episode).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "messages.h"
#include "sim/episode.h"

namespace h2r::simulator {

struct Config {
  std::string simulator_id;        // this simulator's name in EpisodeRequest.simulator_id
  double world_rate_hz = 100.0;    // WorldState publication rate, sim time
  double physics_dt_s = 0.001;     // 1 kHz physics
  double max_sim_time_s = 30.0;    // an episode longer than this fails with "timeout"
  double max_real_time_factor = 5; // pacing (sim s per wall s); 0: as fast as possible
  int max_concurrent_episodes = 1; // more requests wait in a queue
};

// What one call produced, to publish in this order.
struct Outputs {
  std::vector<WorldState> world;
  std::vector<EpisodeStatus> status;
  std::vector<EpisodeOutcome> outcomes;
};

class SimulatorCore final {
 public:
  explicit SimulatorCore(Config config);
  ~SimulatorCore();

  // Accepts the request if it names this simulator (or none); queued when busy.
  void OnRequest(const EpisodeRequest& request, int64_t wall_ns, Outputs& out);
  // Pauses the episode's arm: the human has interrupted it.
  void OnReminder(const Reminder& reminder, int64_t wall_ns, Outputs& out);
  // Applies the correction (or holds, or resumes) and measures the promptness.
  void OnCorrection(const CorrectionCommand& command, int64_t wall_ns, Outputs& out);
  // Advances every running, unpaused episode by up to `sim_budget_s`; checks deadlines of
  // paused ones against wall_ns; finishes episodes that are done.
  void Advance(double sim_budget_s, int64_t wall_ns, Outputs& out);

  bool idle() const { return running_.empty() && queue_.empty(); }
  // The episode being served (first running one), empty when idle.
  std::string busy_episode() const;
  size_t running() const { return running_.size(); }
  const Config& config() const { return config_; }

 private:
  struct Running;
  void Start(const EpisodeRequest& request, int64_t wall_ns, Outputs& out);
  void Finish(Running& r, int64_t wall_ns, Outputs& out);
  void Publish(Running& r, Outputs& out);
  void PublishStatus(Running& r, const std::string& detail, Outputs& out);

  Config config_;
  std::map<std::string, std::unique_ptr<Running>> running_;
  std::vector<EpisodeRequest> queue_;
  std::vector<std::string> finished_;  // ids already served, so a duplicate is ignored
};

}  // namespace h2r::simulator
