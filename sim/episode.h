// One episode of the robot task in an ODE world: layout from the seed, the arm's scripted task
// with an injected mistake, pause and correction, and the outcome judged from physics.
// No DDS, no wall clock: the simulator service and the offline tools drive it step by step.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "messages.h"

namespace h2r::sim {

// What the watching person knows and the robot does not: which object is meant and where it
// should go. Relations are in the person's frame (the person sits at +x facing -x): right of
// is +y, left of is -y, behind is -x; in a bin is kInside. See sim/scenario.h. Used by the simulated participant, by the oracle and for labels; never by a
// service that decides a correction.
struct TaskTruth {
  std::string target_object;   // the person's cup / the defective gear
  std::string target_place;    // the plate (kitchen) / the reject bin (factory)
  Relation relation = Relation::kRightOf;
  GraspPose grasp = GraspPose::kSide;
  ActionKind action = ActionKind::kGrasp;
};

// The scene drawn from the seed: objects and places as the robot perceives them, plus the
// truth of the task. Pure function of (scenario, seed).
struct Layout {
  Scenario scenario = Scenario::kKitchen;
  uint64_t seed = 0;
  std::vector<ObjectInfo> objects;
  std::vector<PlaceInfo> places;
  TaskTruth truth;
};
Layout MakeLayout(Scenario scenario, uint64_t seed);

// The right fix for `mistake` in `layout` (CorrectionKind::kNone for Mistake::kNone).
Correction RightCorrection(const Layout& layout, Mistake mistake);

// The object or place where the mistake is: what a person would point at.
std::string FocusOf(const Layout& layout, Mistake mistake, const RobotPlan& plan);
// The object or place the right correction acts on: the focus, except for a wrong region (the
// object meant) and a factory's wrong bin (the reject bin).
std::string TargetOf(const Layout& layout, Mistake mistake, const RobotPlan& plan);

struct EpisodeConfig {
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  uint64_t seed = 1;
  uint64_t confusion = 0;        // which object a wrong region takes (InitialPlan); 0: nearest
  double physics_dt_s = 0.001;   // 1 kHz
  double max_sim_time_s = 30.0;  // timeout: failure "timeout"
};

struct Outcome {
  bool success = false;
  std::string reason;  // "success", "tipped", "dropped", "wrong_object", "wrong_place", ...
  std::string detail;  // human-readable, with the measured quantity
};

// The watching person's view of the robot: true once the injected mistake shows in what the
// robot does (its approach, its grasp, its placing), so that a person could notice it.
bool MistakeVisible(const Layout& layout, const WorldState& state);

// Episodes are independent: several may run at once, on any threads (one thread per
// episode at a time); each is deterministic by its config alone.
class Episode final {
 public:
  explicit Episode(const EpisodeConfig& config);
  ~Episode();
  Episode(const Episode&) = delete;
  Episode& operator=(const Episode&) = delete;

  // Advances the world by one physics step (the arm holds still while paused).
  void Step();
  double sim_time_s() const;
  int64_t sim_time_ns() const;
  Phase phase() const;
  bool done() const;

  // The human interrupted: the arm stops where it is and holds.
  void Pause();
  bool paused() const;
  // Re-plans from the current state with `correction` and resumes. Returns false, with the
  // reason in *why, when the correction cannot be applied (then the robot carries on).
  bool ApplyCorrection(const Correction& correction, std::string* why);
  // Resumes the paused arm with its original (mistaken) plan.
  void Resume();

  // The world now: joints, gripper, every body to draw, perceived objects and places, plan.
  // episode_id and seq are left for the caller to fill.
  WorldState State() const;
  const Layout& layout() const;
  const EpisodeConfig& config() const;
  // Valid once done().
  Outcome outcome() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace h2r::sim
