// h2r-corrector's core: the paper's eq. 1. Candidate corrections are built from what the
// robot itself perceives (its objects and places, projected into the camera frame the
// attention was computed on); each is scored P(alpha_i | attention) = P(kind, argument) *
// P(target | attention); the arg max is chosen. P(target | attention) is the share of an
// attention map on the target's projected box: for another object to take (retarget) the
// target layer's map (where the words say to act), for a place the second attention layer's.
// When the words describe the object or place meant (colour, darkness, size, position,
// landmark: grounding.h), each candidate's share is weighted by how well the pixels inside its
// box and its position fit the words; a destination or relation the words name clearly rules
// out placements elsewhere (so "put it in the red bin" on the way to the red bin asks for no
// placement change); an object described as the one the robot handles makes a retarget
// unlikely, one described as another makes a change of action or grasp unlikely. What the
// words rule out goes to the candidates left: the ranked probabilities are renormalised.
// A reminder the robot could not use, or an
// answer it is not sure of, gives a safe hold instead: nothing risky moves the robot.
//
// Reads:  AttentionMap, WorldState (the last seconds per episode: the candidates come from the
//         state at the attended frame's time, so that a replay, which plays the world on past
//         the original correction, names the same objects), CameraImage (the robot camera's
//         frames of the last seconds: the attended frame's pixels), ReminderEncoding (the
//         words' tokens), EpisodeOutcome (forget it).
// Writes: CorrectionCommand (the choice, its probability, the ranked alternatives).
#pragma once

#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "messages.h"

namespace h2r::corrector {

struct Config {
  double min_probability = 0.25;  // below this the robot holds instead of acting
  int alternatives = 5;           // ranked alternatives carried in the command
  // A retarget whose object the words do not describe (no colour, size or place the robot can
  // see: "the chipped one", "the other one"), taken on the attention alone with less than this
  // share of it, is asked about instead (a hold with status low_confidence).
  double min_object_share = 0.9;
};

class CorrectorCore final {
 public:
  explicit CorrectorCore(std::string served_by, Config config = {})
      : served_by_(std::move(served_by)), config_(config) {}

  // Keeps the states of the last kHistoryNs of sim time per episode, as their CDR bytes: of the
  // 100 states a second only the attended frame's is ever read, and it is decoded then.
  void OnWorldCdr(const std::string& episode_id, int64_t sim_time_ns, std::vector<uint8_t> cdr);
  void OnWorld(const WorldState& world);  // the same, encoding it (for callers holding a state)
  // Keeps the robot camera's rgb8 frames of the last kHistoryNs per episode.
  void OnImage(CameraImage image);
  // Keeps the tokens of the episode's last few reminders.
  void OnEncoding(const ReminderEncoding& encoding);
  void Forget(const std::string& episode_id) {
    worlds_.erase(episode_id);
    frames_.erase(episode_id);
    words_.erase(episode_id);
  }
  // With `why`, also says in a few lines why: the words as read, each candidate's attention
  // share, looks and grounding score, and the ranked corrections (h2r-corrector --explain).
  CorrectionCommand Decide(const AttentionMap& attention, std::string* why = nullptr) const;
  // Whether everything Decide reads for `attention` has come: the world state and the camera
  // frame of the attended moment and the reminder's words (they travel on other topics, so they
  // may come after the map). The edge holds a map until then, or until its wait runs out.
  bool HasInputs(const AttentionMap& attention) const;

  static constexpr int64_t kHistoryNs = 2'000'000'000;

 private:
  // The newest state at or before `sim_time_ns` (the oldest kept if all are later), decoded;
  // nullopt if the episode has none (or its bytes do not decode).
  std::optional<WorldState> WorldAt(const std::string& episode_id, int64_t sim_time_ns) const;

  std::string served_by_;
  Config config_;
  struct EncodedWorld {
    int64_t sim_time_ns = 0;
    std::vector<uint8_t> cdr;
  };
  std::map<std::string, std::deque<EncodedWorld>> worlds_;  // by episode, in sim-time order
  std::map<std::string, std::deque<CameraImage>> frames_;  // by episode, in sim-time order
  struct Words {
    int64_t sim_time_ns = 0;
    std::vector<std::string> tokens;
  };
  std::map<std::string, std::deque<Words>> words_;  // by episode, the last few reminders
};

// The share of `attention` (row-major grid over the frame of `camera`) that falls on the
// box of `extents` at `pose`.
double AttentionMass(const std::vector<float>& attention, uint32_t cols, uint32_t rows,
                     const CameraIntrinsics& intrinsics, const Pose& camera_pose,
                     const Pose& pose, const Vec3& extents);

}  // namespace h2r::corrector
