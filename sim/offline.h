// One episode run to its end with no bus and no wall clock in the loop: the simulator's
// --offline mode and the benchmark.
#pragma once

#include <optional>
#include <string>

#include "sim/episode.h"

namespace h2r::sim {

struct OfflineResult {
  bool success = false;
  std::string reason;
  std::string detail;
  double sim_time_s = 0;
  double wall_time_s = 0;
  double real_time_factor = 0;  // sim time / wall time
  double visible_at_s = -1;     // when MistakeVisible first held (-1: never)
  double corrected_at_s = -1;   // when the oracle's correction was applied (-1: never)
  bool correction_applied = false;
  Correction correction;
  std::string correction_error;  // why ApplyCorrection refused, if it did
};

// The oracle participant's reaction time (s) between seeing a mistake and the correction.
inline constexpr double kOracleReactionTimeS = 0.5;

// Runs one episode to its end. With `oracle_correction`, when MistakeVisible first holds
// the oracle waits kOracleReactionTimeS, pauses the robot and applies RightCorrection.
// MistakeVisible is polled every `check_period_s` of sim time. `correct_at_s` >= 0 applies
// the oracle's correction at that sim time instead, seen or not (to replay a study episode
// whose alert came then: its report's alert_sim_time_s).
OfflineResult RunOffline(const EpisodeConfig& config, bool oracle_correction,
                         double check_period_s = 0.01, double correct_at_s = -1);

// The world `reaction_s` of sim time after the mistake of `config` first shows (polled every
// `check_period_s`, as a person watching), with the arm still under its own plan; nullopt if
// the episode ends before that (the mistake never showed).
std::optional<WorldState> StateAfterMistake(const EpisodeConfig& config, double reaction_s,
                                            double check_period_s = 0.01);

}  // namespace h2r::sim
