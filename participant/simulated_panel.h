// The simulated participant panel (participant library; h2r-instructor is its edge on the bus):
// watches the robot, notices the mistake once it shows (after a human reaction time, in sim
// time), interrupts with a reminder in their own words, reports where the mistake is, and
// reports trust before and after the robot's correction.
//
// The words come from a WordSource: the reminder generator for the simulated panel, the
// request's own text for `h2r study --reminders`, and (later) a person at a console.
//
// In lockstep (h2r study --lockstep) the simulator steps an episode only as far as the panel's
// WatchProgress allows (the first comes with the episode's first world state): before it has
// noticed the mistake the panel promises silence for its
// shortest reaction time past the newest state it has seen; once it has noticed, until the
// moment it will speak; after the reminder, for good. So the reminder falls at the sim time the
// person means, whatever the messages' delays, and every decision depends on the seeds alone.
//
// When the robot is unsure of the words (a CorrectionCommand that holds for low confidence, the
// first of the episode), it asks which one the person meant and the panel answers once, with
// new words of its own (the generator's, also in a `--reminders` study): a second Reminder at
// the same sim time, the arm being paused.
//
// Reads:  EpisodeRequest, WorldState, CorrectionCommand, EpisodeOutcome.
// Writes: Reminder, HumanAnnotation (scoring and labels only), TrustReport (before, after),
//         WatchProgress (lockstep; `watcher` is left for the edge to fill).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "messages.h"
#include "participant/trust_model.h"
#include "participant/reminders.h"
#include "sim/episode.h"
#include "watch_progress.h"

namespace h2r::participant {

struct Config {
  uint64_t panel_seed = 1;             // the panel's individual differences
  double reaction_time_mean_s = 0.55;  // noticing -> typing starts (sim time)
  double reaction_time_sd_s = 0.12;
  double reaction_time_min_s = 0.25;
  uint32_t grid_cols = 8;              // the focus region is reported on this grid
  uint32_t grid_rows = 8;              // of the robot camera's image
  Split reminder_split = Split::kTrain;  // which paraphrase families the panel writes with
  ParticipantTrustParams trust;        // how trust responds (participant_trust.h)
};

struct Outputs {
  std::vector<Reminder> reminders;
  std::vector<HumanAnnotation> annotations;
  std::vector<TrustReport> trust;
  std::vector<WatchProgress> progress;
};

// A new promise goes out when it reaches this much sim time past the last one (or the panel
// noticed, or spoke): about ten WatchProgress a second of sim time.
inline constexpr int64_t kProgressStepNs = 100'000'000;

// Writes the reminder for a noticed mistake. Returns the text ("" when it cannot).
using WordSource = std::function<std::string(const ReminderContext& context,
                                             const WritingStyle& style, std::mt19937_64& rng)>;
// The simulated panel's words: GenerateReminder with the configured split.
WordSource GeneratedWords(Split split);

class SimulatedPanel final {
 public:
  explicit SimulatedPanel(Config config, WordSource words = {});
  ~SimulatedPanel();

  void OnRequest(const EpisodeRequest& request, Outputs& out);
  void OnWorld(const WorldState& world, Outputs& out);
  // Answers the robot's question (see above); anything else is ignored.
  void OnCorrection(const CorrectionCommand& command, Outputs& out);
  void OnOutcome(const EpisodeOutcome& outcome, Outputs& out);

  size_t active() const { return episodes_.size(); }

 private:
  struct Watch;
  void Alert(Watch& w, const WorldState& world, Outputs& out);
  void Promise(Watch& w, Outputs& out);
  // The participant's answer to the robot's question `question` (a hold that asks).
  std::string Answer(const ReminderContext& context, const WritingStyle& style,
                     const CorrectionCommand& question, std::mt19937_64& rng) const;

  Config config_;
  WordSource words_;
  std::map<std::string, std::unique_ptr<Watch>> episodes_;
  // The newest world state of episodes whose request has not come yet (it travels from the
  // study, the state from the simulator, and across hosts the state may come first): taken in
  // when the request comes, so that the first promise is not lost. The last kEarlyKept only.
  std::map<std::string, WorldState> early_;
  std::vector<std::string> early_order_;
  static constexpr size_t kEarlyKept = 32;
  std::map<std::string, ParticipantTrust> participants_;  // by participant name
};

// The grid cells (row-major) where the box of `extents` at `pose` appears in the robot camera of
// (scenario, seed): each cell the box covers a quarter of, or that holds a quarter of the box;
// the centre cell at least when it is visible at all.
std::vector<uint32_t> FocusCells(Scenario scenario, uint64_t seed, const Pose& pose,
                                 const Vec3& extents, uint32_t cols, uint32_t rows);

// "p007" -> 7; any other name hashes to a stable index.
uint64_t ParticipantIndex(const std::string& participant);

}  // namespace h2r::participant
