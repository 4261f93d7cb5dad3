#include "simulator_core.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace h2r::simulator {

struct SimulatorCore::Running {
  EpisodeRequest request;
  std::unique_ptr<sim::Episode> episode;
  uint64_t seq = 0;
  int64_t next_world_ns = 0;
  Phase last_phase = Phase::kSetup;
  bool last_paused = false;
  int64_t started_wall_ns = 0;
  // The human's interruption and the robot's answer.
  bool reminder_received = false;
  double alert_sim_time_s = 0;
  int64_t reminder_published_wall_ns = 0;
  int64_t deadline_wall_ns = 0;
  bool waiting_for_correction = false;
  bool correction_received = false;
  bool correction_applied = false;
  Correction applied;
  double latency_ms = -1;
  std::vector<std::string> served_by;
  std::string note;            // why the robot did what it did after the pause
  bool held = false;           // the corrector asked for a safe stop
  // A person at the console: stopped the arm (interrupted), is typing (awaiting_words until
  // words_deadline_wall_ns), or is asked a question after a hold (asked, then awaiting_words).
  bool interrupted = false;
  bool awaiting_words = false;
  bool asked = false;
  int64_t words_deadline_wall_ns = 0;
  // Flow control with the renderer.
  int64_t frame_ns = -1;       // sim time of the newest frame delivered, -1: none yet
  int64_t sync_base_ns = -1;   // sim time from which frames were first awaited, -1: not yet
  bool frame_waited_out = false;  // went on without a frame; waits again once one comes
  bool waiting_for_frame = false;  // held at the limit since waiting_since_wall_ns
  int64_t waiting_since_wall_ns = 0;
  // Lockstep.
  int64_t last_world_ns = -1;       // sim time of the newest WorldState published
  uint32_t reminders_received = 0;  // every Reminder of the episode, used or not
  Hold hold;                        // what it waits for (kNone: nothing), since hold_since_wall_ns
  int64_t hold_since_wall_ns = 0;
  std::string lockstep_failure;     // a wait ran past lockstep_wait_s: the episode fails
};

SimulatorCore::SimulatorCore(Config config) : config_(std::move(config)) {}
SimulatorCore::~SimulatorCore() = default;

void SimulatorCore::OnRequest(const EpisodeRequest& request, int64_t wall_ns, Outputs& out) {
  if (!request.simulator_id.empty() && request.simulator_id != config_.simulator_id) return;
  if (running_.contains(request.episode_id) ||
      std::find(finished_.begin(), finished_.end(), request.episode_id) != finished_.end()) {
    return;  // a duplicate request (e.g. a study re-sending): served once
  }
  if (static_cast<int>(running_.size()) < config_.max_concurrent_episodes) {
    Start(request, wall_ns, out);
  } else {
    queue_.push_back(request);
  }
}

void SimulatorCore::Start(const EpisodeRequest& request, int64_t wall_ns, Outputs& out) {
  auto r = std::make_unique<Running>();
  r->request = request;
  sim::EpisodeConfig cfg;
  cfg.scenario = request.scenario;
  cfg.mistake = request.mistake;
  cfg.seed = request.seed;
  cfg.confusion = request.confusion;
  cfg.physics_dt_s = config_.physics_dt_s;
  cfg.max_sim_time_s = config_.max_sim_time_s;
  r->episode = std::make_unique<sim::Episode>(cfg);
  r->started_wall_ns = wall_ns;
  r->last_phase = r->episode->phase();
  Running& ref = *r;
  running_[request.episode_id] = std::move(r);
  PublishStatus(ref, config_.lockstep ? "started (lockstep)" : "started", out);
  Publish(ref, out);
}

void SimulatorCore::OnInterruption(const Interruption& interruption, int64_t wall_ns,
                                   Outputs& out) {
  auto it = running_.find(interruption.episode_id);
  if (it == running_.end()) return;
  Running& r = *it->second;
  if (r.reminder_received || r.awaiting_words || r.episode->done()) return;
  r.interrupted = true;
  r.awaiting_words = true;
  r.words_deadline_wall_ns = wall_ns + static_cast<int64_t>(config_.interruption_wait_s * 1e9);
  r.episode->Pause();
  PublishStatus(r, "paused by " + interruption.participant + " (" + interruption.cause + ")", out);
  Publish(r, out);
}

void SimulatorCore::OnReminder(const Reminder& reminder, int64_t wall_ns, Outputs& out) {
  auto it = running_.find(reminder.episode_id);
  if (it == running_.end()) return;
  Running& r = *it->second;
  ++r.reminders_received;  // counted even when not used: the watcher counts what it sent
  if (r.episode->done()) return;
  const bool answer = r.asked && r.awaiting_words;  // the person answers the robot's question
  if (r.reminder_received && !answer) return;  // one interruption per episode
  r.awaiting_words = false;
  r.held = false;
  r.reminder_received = true;
  if (!answer) r.alert_sim_time_s = static_cast<double>(reminder.sim_time_ns) * 1e-9;
  r.reminder_published_wall_ns = reminder.published_wall_ns;
  // In lockstep sim time stands still until the correction comes; the wall-time limit is only
  // for a path that has failed.
  r.deadline_wall_ns =
      wall_ns + static_cast<int64_t>(
                    (config_.lockstep ? config_.lockstep_wait_s : r.request.correction_deadline_s) *
                    1e9);
  r.waiting_for_correction = true;
  r.episode->Pause();
  PublishStatus(r, answer ? "the person answered the robot's question"
                          : "paused by the human's reminder", out);
  Publish(r, out);
}

void SimulatorCore::OnCorrection(const CorrectionCommand& command, int64_t wall_ns,
                                 Outputs& out) {
  auto it = running_.find(command.episode_id);
  if (it == running_.end()) return;
  Running& r = *it->second;
  if (!r.waiting_for_correction) return;  // late (after the deadline) or unasked: ignored
  r.waiting_for_correction = false;
  r.correction_received = true;
  if (r.reminder_published_wall_ns > 0) {
    r.latency_ms = static_cast<double>(wall_ns - r.reminder_published_wall_ns) * 1e-6;
  }
  r.served_by = command.served_by;
  const CorrectionKind kind = command.choice.kind;
  if (command.status != Status::kOk || kind == CorrectionKind::kHold) {
    // Nothing risky on a reminder the robot could not understand: stop safely.
    r.held = true;
    r.note = "robot held still: " +
             (command.reason.empty() ? std::string(Name(command.status)) : command.reason);
    PublishStatus(r, r.note, out);
    // The robot asks back once, and waits for the answer, a second Reminder: when a person
    // stopped it (the console shows its question), and when it is unsure of the words (the
    // simulated participant answers too).
    const bool unsure = command.status == Status::kLowConfidence;
    if (!r.asked && (r.interrupted || (config_.ask_when_unsure && unsure))) {
      r.asked = true;
      r.awaiting_words = true;
      const double wait = r.interrupted ? config_.interruption_wait_s
                          : config_.lockstep ? config_.lockstep_wait_s
                                             : config_.answer_wait_s;
      r.words_deadline_wall_ns = wall_ns + static_cast<int64_t>(wait * 1e9);
      return;
    }
    Finish(r, wall_ns, out);
    running_.erase(it);
    return;
  }
  if (kind == CorrectionKind::kNone) {
    r.note = "corrector found nothing to change; resumed";
    r.episode->Resume();
  } else {
    std::string why;
    if (r.episode->ApplyCorrection(command.choice, &why)) {
      r.correction_applied = true;
      r.applied = command.choice;
      r.note = "applied " + Describe(command.choice);
    } else {
      r.note = "could not apply " + Describe(command.choice) + ": " + why + "; resumed";
      r.episode->Resume();
    }
  }
  PublishStatus(r, r.note, out);
}

void SimulatorCore::OnWatch(const WatchProgress& progress) {
  if (!config_.lockstep || progress.episode_id.empty()) return;
  if (std::find(finished_.begin(), finished_.end(), progress.episode_id) != finished_.end()) return;
  auto [it, fresh] = watch_.try_emplace(progress.episode_id);
  if (fresh) {
    watch_order_.push_back(progress.episode_id);
    // Promises for episodes never requested here (another simulator's) are kept only so long.
    constexpr size_t kKept = 4096;
    for (size_t i = 0; watch_order_.size() > kKept && i < watch_order_.size();) {
      const std::string& id = watch_order_[i];
      const bool mine = running_.contains(id) ||
                        std::any_of(queue_.begin(), queue_.end(),
                                    [&](const EpisodeRequest& q) { return q.episode_id == id; });
      if (mine) {
        ++i;
        continue;
      }
      watch_.erase(id);
      watch_order_.erase(watch_order_.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
  WatchProgress& kept = watch_[progress.episode_id][progress.watcher];
  if (progress.reminders_sent < kept.reminders_sent) return;  // older than the one kept
  kept = progress;
}

std::string SimulatorCore::Hold::Describe() const {
  switch (kind) {
    case Kind::kNone: return "nothing";
    case Kind::kFirstPromise: return "the participant's first WatchProgress";
    case Kind::kReminder: return "the Reminder that " + watcher + " sent";
    case Kind::kPromise: return "WatchProgress past sim time " + std::to_string(sim_ns) + " ns";
    case Kind::kRenderer: return "a live renderer";
    case Kind::kFrame: return "the renderer's frame of sim time " + std::to_string(sim_ns) + " ns";
  }
  return "nothing";
}

SimulatorCore::Hold SimulatorCore::LockstepHold(const Running& r, int64_t* bound_ns) const {
  *bound_ns = std::numeric_limits<int64_t>::max();
  auto w = watch_.find(r.request.episode_id);
  if (w == watch_.end() || w->second.empty()) return {Hold::Kind::kFirstPromise, "", 0};
  for (const auto& [watcher, p] : w->second) {
    if (p.reminders_sent > r.reminders_received) return {Hold::Kind::kReminder, watcher, 0};
    if (p.quiet_until_sim_ns >= 0) *bound_ns = std::min(*bound_ns, p.quiet_until_sim_ns);
  }
  if (r.last_world_ns >= *bound_ns) return {Hold::Kind::kPromise, "", *bound_ns};
  return {};
}

bool SimulatorCore::HoldTooLong(Running& r, const Hold& why, int64_t wall_ns) {
  if (!(r.hold == why)) {  // something new to wait for: the last wait was answered
    r.hold = why;
    r.hold_since_wall_ns = wall_ns;
  }
  if (wall_ns - r.hold_since_wall_ns <= static_cast<int64_t>(config_.lockstep_wait_s * 1e9)) {
    return false;
  }
  std::ostringstream detail;
  detail << "lockstep: waited " << config_.lockstep_wait_s << " s of wall time for "
         << why.Describe() << " at sim time " << r.episode->sim_time_s() << " s";
  r.lockstep_failure = detail.str();
  return true;
}

void SimulatorCore::OnFrame(const std::string& episode_id, int64_t sim_time_ns) {
  auto it = running_.find(episode_id);
  if (it == running_.end()) return;
  Running& r = *it->second;
  if (sim_time_ns <= r.frame_ns) return;  // an older frame, or the same one again
  r.frame_ns = sim_time_ns;
  r.frame_waited_out = false;  // the renderer delivers again: keep in step with it
}

bool SimulatorCore::WaitingForFrame(const std::string& episode_id) const {
  auto it = running_.find(episode_id);
  return it != running_.end() && it->second->waiting_for_frame;
}

void SimulatorCore::Advance(double sim_budget_s, int64_t wall_ns, Outputs& out) {
  const int64_t world_period_ns = static_cast<int64_t>(std::llround(1e9 / config_.world_rate_hz));
  // The renderer's frame period, computed as the renderer computes it.
  const int64_t camera_period_ns =
      static_cast<int64_t>(std::llround(1e9 / std::max(config_.camera_rate_hz, 1e-3)));
  std::vector<std::string> done;
  stepped_ = false;
  for (auto& [id, rp] : running_) {
    Running& r = *rp;
    sim::Episode& ep = *r.episode;
    if (r.awaiting_words) {
      if (wall_ns < r.words_deadline_wall_ns) continue;  // the person is typing
      r.awaiting_words = false;
      if (r.asked) {  // nobody answered the robot's question: it stays held
        done.push_back(id);
        continue;
      }
      r.note = "no words within " + std::to_string(config_.interruption_wait_s) +
               " s of the stop; the robot carried on";
      ep.Resume();
      PublishStatus(r, r.note, out);
    }
    if (r.waiting_for_correction) {
      if (wall_ns >= r.deadline_wall_ns && config_.lockstep) {
        r.waiting_for_correction = false;
        std::ostringstream detail;
        detail << "lockstep: no CorrectionCommand within " << config_.lockstep_wait_s
               << " s of wall time after the reminder (the correction path failed)";
        r.lockstep_failure = detail.str();
        done.push_back(id);
        continue;
      }
      if (wall_ns >= r.deadline_wall_ns) {
        r.waiting_for_correction = false;
        r.note = "no correction within " + std::to_string(r.request.correction_deadline_s) +
                 " s; the robot carried on";
        ep.Resume();
        PublishStatus(r, r.note, out);
      } else {
        continue;  // the arm holds while the human waits for the robot's answer
      }
    }
    int64_t end_ns = ep.sim_time_ns() + static_cast<int64_t>(sim_budget_s * 1e9);
    int64_t bound_ns = std::numeric_limits<int64_t>::max();  // lockstep: the watchers' promise
    if (config_.lockstep) {
      Hold why = LockstepHold(r, &bound_ns);
      // The frames are an input like the others: without a renderer heard from, nothing steps.
      if (why.kind == Hold::Kind::kNone && config_.sync_with_renderer && !renderer_alive_) {
        why.kind = Hold::Kind::kRenderer;
      }
      if (why.kind != Hold::Kind::kNone) {
        if (HoldTooLong(r, why, wall_ns)) done.push_back(id);
        continue;
      }
    }
    // Flow control: no further than camera_frames_ahead camera periods (and one world-state
    // period) beyond the newest frame delivered, or beyond where waiting for frames began.
    // In lockstep it never goes on without the frames.
    if (config_.sync_with_renderer && renderer_alive_ && (config_.lockstep || !r.frame_waited_out)) {
      if (r.frame_ns < 0 && r.sync_base_ns < 0) r.sync_base_ns = ep.sim_time_ns();
      const int64_t base = std::max(r.frame_ns, r.sync_base_ns);
      const int64_t limit_ns =
          base + std::max(config_.camera_frames_ahead, 1) * camera_period_ns + world_period_ns;
      if (ep.sim_time_ns() >= limit_ns) {
        if (!r.waiting_for_frame) {
          r.waiting_for_frame = true;
          r.waiting_since_wall_ns = wall_ns;
        }
        if (config_.lockstep) {
          if (HoldTooLong(r, {Hold::Kind::kFrame, "", base}, wall_ns)) done.push_back(id);
          continue;
        }
        if (wall_ns - r.waiting_since_wall_ns < static_cast<int64_t>(config_.frame_wait_s * 1e9)) {
          continue;  // the renderer is behind: hold the world where it is
        }
        // The renderer is alive but delivers nothing: go on without it, and say so.
        r.frame_waited_out = true;
        ++frames_waited_out_;
      } else {
        end_ns = std::min(end_ns, limit_ns);
      }
    }
    if (r.waiting_for_frame) {
      frame_wait_total_ns_ += wall_ns - r.waiting_since_wall_ns;
      r.waiting_for_frame = false;
      if (!renderer_alive_) ++frames_waited_out_;  // the renderer went away meanwhile
    }
    r.hold = {};
    while (!ep.done() && ep.sim_time_ns() < end_ns && !r.waiting_for_correction &&
           r.last_world_ns < bound_ns) {
      ep.Step();
      stepped_ = true;
      if (ep.sim_time_ns() >= r.next_world_ns) {
        Publish(r, out);
        r.next_world_ns += world_period_ns;
      }
      if (ep.phase() != r.last_phase || ep.paused() != r.last_paused) PublishStatus(r, "", out);
    }
    if (ep.done()) done.push_back(id);
  }
  for (const std::string& id : done) {
    Finish(*running_[id], wall_ns, out);
    running_.erase(id);
  }
  while (!queue_.empty() &&
         static_cast<int>(running_.size()) < config_.max_concurrent_episodes) {
    EpisodeRequest next = queue_.front();
    queue_.erase(queue_.begin());
    Start(next, wall_ns, out);
  }
}

void SimulatorCore::Publish(Running& r, Outputs& out) {
  WorldState w = r.episode->State();
  w.episode_id = r.request.episode_id;
  w.seq = r.seq++;
  w.sim_time_ns = r.episode->sim_time_ns();
  r.last_world_ns = w.sim_time_ns;
  out.world.push_back(std::move(w));
}

void SimulatorCore::PublishStatus(Running& r, const std::string& detail, Outputs& out) {
  EpisodeStatus s;
  s.episode_id = r.request.episode_id;
  s.sim_time_ns = r.episode->sim_time_ns();
  s.simulator_id = config_.simulator_id;
  s.phase = r.episode->phase();
  s.paused = r.episode->paused();
  s.detail = detail;
  r.last_phase = s.phase;
  r.last_paused = s.paused;
  out.status.push_back(std::move(s));
}

void SimulatorCore::Finish(Running& r, int64_t wall_ns, Outputs& out) {
  Publish(r, out);  // the final world, as judged
  EpisodeOutcome o;
  o.episode_id = r.request.episode_id;
  o.sim_time_ns = r.episode->sim_time_ns();
  o.simulator_id = config_.simulator_id;
  if (!r.lockstep_failure.empty()) {
    o.success = false;
    o.reason = "lockstep_timeout";
    o.detail = r.lockstep_failure;
  } else if (r.held) {
    o.success = false;
    o.reason = "held";
    o.detail = r.note;
  } else {
    const sim::Outcome judged = r.episode->outcome();
    o.success = judged.success;
    o.reason = judged.reason;
    o.detail = judged.detail + (r.note.empty() ? "" : " (" + r.note + ")");
  }
  o.reminder_received = r.reminder_received;
  o.alert_sim_time_s = r.alert_sim_time_s;
  o.correction_received = r.correction_received;
  o.correction_applied = r.correction_applied;
  o.applied = r.applied;
  o.latency_ms = r.latency_ms;
  o.sim_duration_s = r.episode->sim_time_s();
  o.wall_duration_s = static_cast<double>(wall_ns - r.started_wall_ns) * 1e-9;
  o.served_by = r.served_by;
  out.outcomes.push_back(std::move(o));
  finished_.push_back(r.request.episode_id);
  watch_.erase(r.request.episode_id);
  std::erase(watch_order_, r.request.episode_id);
  if (finished_.size() > 100000) finished_.erase(finished_.begin(), finished_.begin() + 50000);
}

std::string SimulatorCore::busy_episode() const {
  return running_.empty() ? std::string() : running_.begin()->first;
}

}  // namespace h2r::simulator
