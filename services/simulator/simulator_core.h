// h2r-simulator's core: runs episodes of the sim library for the study, one step function
// per input, no DDS and no clock (wall times come in as arguments).
//
// Reads:  EpisodeRequest (start an episode), Interruption (a person stopped the arm: pause and
//         wait for their words), Reminder (the human interrupts: pause),
//         CorrectionCommand (apply the fix, resume), CameraImage (flow control: which world
//         state the renderer has shown), ServiceHeartbeat (whether a renderer is alive),
//         WatchProgress (lockstep: how far the simulated participant has watched).
// Writes: WorldState (at world_rate_hz of sim time), EpisodeStatus (every phase change),
//         EpisodeOutcome (once per episode).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "interruption.h"
#include "messages.h"
#include "sim/episode.h"
#include "watch_progress.h"

namespace h2r::simulator {

struct Config {
  std::string simulator_id;        // this simulator's name in EpisodeRequest.simulator_id
  double world_rate_hz = 100.0;    // WorldState publication rate, sim time
  double physics_dt_s = 0.001;     // 1 kHz physics
  double max_sim_time_s = 30.0;    // an episode longer than this fails with "timeout"
  double max_real_time_factor = 5; // pacing (sim s per wall s); 0: as fast as possible
  int max_concurrent_episodes = 1; // more requests wait in a queue
  // Flow control with the renderer (lockstep, as sensor-synced simulators do): while a renderer
  // is alive an episode runs at most camera_frames_ahead camera periods (plus one world-state
  // period, so that the state the next frame shows gets published) beyond the newest
  // robot-camera frame delivered for it, so the renderer never falls behind and drops frames.
  // With 1 the simulator and the renderer take turns; with a few the renderer draws one frame
  // while the physics runs on to the next (the renderer's WorldState reader keeps 64 states,
  // so the world states in flight, frames_ahead * world_rate_hz / camera_rate_hz, must stay
  // well below that). camera_rate_hz must be the renderer's rate_hz. When no frame comes for
  // frame_wait_s of wall time the episode goes on without (counted in frames_waited_out())
  // until the renderer delivers again.
  bool sync_with_renderer = true;
  double camera_rate_hz = 15.0;    // the renderer's frame rate, sim time
  int camera_frames_ahead = 2;     // camera periods the physics may run past the newest frame
  double frame_wait_s = 0.5;       // longest wall wait for one frame
  // A person at the console (an Interruption) stops the arm before they type: it waits this
  // many wall seconds for their Reminder (and again for their answer when the robot holds and
  // asks), then carries on with its plan.
  double interruption_wait_s = 120.0;
  // When the corrector holds because it is unsure (low confidence), the robot asks which one
  // was meant, once, and waits this many wall seconds for the answer (lockstep_wait_s in
  // lockstep); without one it stays held.
  bool ask_when_unsure = true;
  double answer_wait_s = 10.0;
  // Lockstep (h2r study --lockstep): sim time is the only clock. An episode steps only as far as
  // every input it needs has come: the renderer's frames (no going on without them), the
  // watcher's promise (WatchProgress: it advances until it has published a WorldState at or past
  // quiet_until_sim_ns, and holds while a reminder the watcher sent is on its way), the
  // correction (sim time stands still from the reminder to the CorrectionCommand, with no
  // deadline in sim time). What it waits for longer than lockstep_wait_s of wall time fails the
  // episode (reason "lockstep_timeout", the detail says what it waited for): the path is declared
  // failed rather than the world going on differently. Then every decision depends on the seeds
  // and inputs alone. Off: real time, paced by the wall clock (max_real_time_factor).
  bool lockstep = false;
  double lockstep_wait_s = 30.0;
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
  // Pauses the episode's arm at once and waits up to interruption_wait_s for the person's
  // Reminder; the correction deadline starts with the Reminder. Ignored once a Reminder came.
  void OnInterruption(const Interruption& interruption, int64_t wall_ns, Outputs& out);
  // Pauses the episode's arm: the human has interrupted it. After an Interruption, a hold (the
  // robot unsure) waits for a second Reminder, the person's answer to the robot's question.
  void OnReminder(const Reminder& reminder, int64_t wall_ns, Outputs& out);
  // Applies the correction (or holds, or resumes) and measures the promptness.
  void OnCorrection(const CorrectionCommand& command, int64_t wall_ns, Outputs& out);
  // Lockstep: a watcher's newest promise for an episode (kept for one not started yet too).
  void OnWatch(const WatchProgress& progress);
  // Advances every running, unpaused episode by up to `sim_budget_s` (less where it waits for
  // the renderer's frames); checks deadlines of paused ones against wall_ns; finishes episodes
  // that are done.
  void Advance(double sim_budget_s, int64_t wall_ns, Outputs& out);

  // Flow control. A robot-camera frame of the episode, showing the world at sim_time_ns, has
  // been delivered.
  void OnFrame(const std::string& episode_id, int64_t sim_time_ns);
  // Whether some renderer is alive now (heartbeats); without one nothing waits for frames.
  void SetRendererAlive(bool alive) { renderer_alive_ = alive; }
  bool renderer_alive() const { return renderer_alive_; }
  // True when Advance left the episode where it is to wait for a frame (not paused, not done).
  bool WaitingForFrame(const std::string& episode_id) const;
  // Frames waited for in vain (frame_wait_s passed): the episode went on without them.
  uint64_t frames_waited_out() const { return frames_waited_out_; }
  // Wall time spent waiting for frames, all episodes, seconds.
  double frame_wait_total_s() const { return static_cast<double>(frame_wait_total_ns_) * 1e-9; }

  bool idle() const { return running_.empty() && queue_.empty(); }
  // True when the last Advance stepped some episode (in lockstep: more may be ready at once).
  bool stepped() const { return stepped_; }
  // The episode being served (first running one), empty when idle.
  std::string busy_episode() const;
  size_t running() const { return running_.size(); }
  const Config& config() const { return config_; }

 private:
  struct Running;
  void Start(const EpisodeRequest& request, int64_t wall_ns, Outputs& out);
  void Finish(Running& r, int64_t wall_ns, Outputs& out);
  // Lockstep: what an episode waits for. Compared every tick, put into words only when the
  // wait fails.
  struct Hold {
    enum class Kind { kNone, kFirstPromise, kReminder, kPromise, kRenderer, kFrame };
    Kind kind = Kind::kNone;
    std::string watcher;  // kReminder: who sent it
    int64_t sim_ns = 0;   // kPromise: the promise's sim time; kFrame: the frame's
    bool operator==(const Hold&) const = default;
    std::string Describe() const;
  };
  // Lockstep: why the episode may not step now (kNone: it may), and the sim time up to which it
  // may publish world states (its watchers' promise).
  Hold LockstepHold(const Running& r, int64_t* bound_ns) const;
  // Lockstep: holds the episode; true when it has waited past lockstep_wait_s (then it fails).
  bool HoldTooLong(Running& r, const Hold& why, int64_t wall_ns);
  void Publish(Running& r, Outputs& out);
  void PublishStatus(Running& r, const std::string& detail, Outputs& out);

  Config config_;
  std::map<std::string, std::unique_ptr<Running>> running_;
  std::vector<EpisodeRequest> queue_;
  std::vector<std::string> finished_;  // ids already served, so a duplicate is ignored
  // Lockstep: each episode's watchers and their newest promise (by watcher), for episodes
  // running, queued or not yet requested here (a promise may arrive before its request).
  std::map<std::string, std::map<std::string, WatchProgress>> watch_;
  std::vector<std::string> watch_order_;  // episode ids in watch_, oldest first (bounded)
  bool stepped_ = false;
  bool renderer_alive_ = false;
  uint64_t frames_waited_out_ = 0;
  int64_t frame_wait_total_ns_ = 0;
};

}  // namespace h2r::simulator
