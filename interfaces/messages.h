// Plain C++ mirrors of the messages in h2r.idl, for service cores (which never see DDS).
// Field for field the same as the IDL; interfaces/bus converts to and from the idlc C types.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace h2r {

// Enumerations: same order as in h2r.idl.
enum class Scenario : int32_t { kKitchen, kFactory };
enum class Mistake : int32_t { kNone, kWrongAction, kWrongRegion, kWrongPose, kWrongSpatialRelation };
enum class Phase : int32_t {
  kSetup, kApproach, kGrasp, kLift, kTransport, kPlace, kRelease, kRetreat, kPaused, kCorrecting,
  kDone
};
enum class ActionKind : int32_t { kGrasp, kPush };
enum class GraspPose : int32_t { kSide, kTop, kTilted };
enum class Relation : int32_t { kRightOf, kLeftOf, kInFrontOf, kBehind, kInside, kFarFrom };
enum class CorrectionKind : int32_t {
  kNone, kChangeAction, kRetarget, kChangeGrasp, kChangePlacement, kHold
};
enum class TrustPhase : int32_t { kBefore, kAfter };
enum class Status : int32_t {
  kOk, kEmpty, kNoise, kTooLong, kInvalidUtf8, kForeignLanguage, kNoModel, kNoImage,
  kLowConfidence, kUpstreamError
};

inline constexpr int kNumMistakes = 5;
inline constexpr int kNumCorrectionKinds = 6;

// Names used on the command line, in reports and in JSON ("kitchen", "wrong_pose", ...).
std::string_view Name(Scenario v);
std::string_view Name(Mistake v);
std::string_view Name(Phase v);
std::string_view Name(ActionKind v);
std::string_view Name(GraspPose v);
std::string_view Name(Relation v);
std::string_view Name(CorrectionKind v);
std::string_view Name(TrustPhase v);
std::string_view Name(Status v);
// Parses a name as printed by Name(); nullopt for an unknown name.
template <typename E>
std::optional<E> Parse(std::string_view name);

struct Vec3 { double x = 0, y = 0, z = 0; };
struct Quat { double w = 1, x = 0, y = 0, z = 0; };
struct Pose { Vec3 position; Quat orientation; };
struct Rgba { float r = 0, g = 0, b = 0, a = 1; };

struct Correction {
  CorrectionKind kind = CorrectionKind::kNone;
  ActionKind action = ActionKind::kGrasp;
  std::string target_object;
  GraspPose grasp = GraspPose::kSide;
  Relation relation = Relation::kRightOf;
  std::string target_place;
  bool operator==(const Correction&) const = default;
};
// "retarget(cup_2)", "change_grasp(side)", ... for logs and reports.
std::string Describe(const Correction& c);

struct EpisodeRequest {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string study_id;
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  uint64_t seed = 0;
  std::string participant;
  int32_t case_number = 0;
  std::string simulator_id;
  double correction_deadline_s = 2.0;
  std::string reminder_text;
  uint64_t confusion = 0;  // wrong region: 0 the nearest object of the kind, else any other
};

struct EpisodeStatus {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string simulator_id;
  Phase phase = Phase::kSetup;
  bool paused = false;
  std::string detail;
};

struct EpisodeOutcome {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string simulator_id;
  bool success = false;
  std::string reason;
  std::string detail;
  bool reminder_received = false;
  double alert_sim_time_s = 0;
  bool correction_received = false;
  bool correction_applied = false;
  Correction applied;
  double latency_ms = -1;
  double sim_duration_s = 0;
  double wall_duration_s = 0;
  std::vector<std::string> served_by;
};

struct JointState { std::string name; double position = 0, velocity = 0, effort = 0; };
struct GripperState { double opening = 1; bool closed = false; std::string held_object; };
struct BodyState {
  std::string name;
  std::string mesh;
  Rgba color;
  Vec3 scale{1, 1, 1};
  Pose pose;
  uint16_t label = 0;
};
struct ObjectInfo {
  std::string id, category, color, shape, size;
  Pose pose;
  Vec3 extents;
  uint16_t label = 0;
};
struct PlaceInfo { std::string id, kind; Pose pose; Vec3 extents; };
struct RobotPlan {
  ActionKind action = ActionKind::kGrasp;
  std::string target_object;
  GraspPose grasp = GraspPose::kSide;
  Relation relation = Relation::kRightOf;
  std::string target_place;
};

struct WorldState {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  uint64_t seq = 0;
  Scenario scenario = Scenario::kKitchen;
  uint64_t seed = 0;
  Phase phase = Phase::kSetup;
  bool paused = false;
  std::vector<JointState> joints;
  GripperState gripper;
  Pose end_effector;
  std::vector<BodyState> bodies;
  std::vector<ObjectInfo> objects;
  std::vector<PlaceInfo> places;
  RobotPlan plan;
};

struct CameraIntrinsics { double fx = 0, fy = 0, cx = 0, cy = 0; uint32_t width = 0, height = 0; };

struct CameraImage {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  uint64_t world_seq = 0;
  std::string camera;
  uint32_t width = 0, height = 0;
  std::string encoding = "rgb8";
  uint32_t step = 0;
  std::vector<uint8_t> data;
  CameraIntrinsics intrinsics;
  Pose camera_pose;
};

struct SegmentationImage {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  uint64_t world_seq = 0;
  std::string camera;
  uint32_t width = 0, height = 0;
  std::vector<uint16_t> labels;
  std::vector<std::string> label_names;
};

struct Reminder {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  int64_t published_wall_ns = 0;
  std::string participant;
  std::string text;
  std::string language = "en";
};

struct HumanAnnotation {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string participant;
  Mistake mistake = Mistake::kNone;
  uint32_t grid_cols = 0, grid_rows = 0;
  std::vector<uint32_t> focus_cells;
  std::string focus_object;
  Correction expected;
  double reaction_time_s = 0;
};

struct TrustReport {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string participant;
  TrustPhase phase = TrustPhase::kBefore;
  int32_t level = 3;
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  int32_t case_number = 0;
};

struct TrustEstimate {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  std::string participant;
  double mean = 0.5, variance = 0, alpha = 1, beta = 1;
  uint32_t reports = 0;
  int32_t last_level = 0;
};

struct TokenMapping { std::string word, mapped_to; };

struct ReminderEncoding {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  int64_t reminder_wall_ns = 0;
  Status status = Status::kOk;
  std::string status_detail;
  std::vector<std::string> tokens;
  std::vector<TokenMapping> unknown_words;
  std::vector<float> question;
  std::string model_version;
  std::string served_by;
};

struct AttentionMap {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  int64_t reminder_wall_ns = 0;
  Status status = Status::kOk;
  std::string status_detail;
  int64_t image_sim_time_ns = 0;
  uint64_t image_world_seq = 0;
  uint32_t grid_cols = 0, grid_rows = 0;
  std::vector<float> attention1, attention2;
  uint32_t peak_cell = 0;
  std::vector<float> mistake_probs;
  std::vector<float> correction_probs;
  std::vector<float> fused;
  std::string model_version;
  std::vector<std::string> served_by;
  CameraIntrinsics intrinsics;
  Pose camera_pose;
  std::vector<float> argument_probs;
  std::vector<float> target_attention;
};

struct RankedCorrection { Correction correction; double probability = 0; };

struct CorrectionCommand {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  int64_t reminder_wall_ns = 0;
  Status status = Status::kOk;
  std::string reason;
  Correction choice;
  double probability = 0;
  std::vector<RankedCorrection> alternatives;
  std::vector<std::string> served_by;
};

struct ServiceHeartbeat {
  std::string instance;
  std::string service;
  std::string version;
  std::string host;
  int32_t pid = 0;
  int64_t wall_ns = 0;
  bool stopping = false;
  std::string busy_episode;
  uint64_t dropped = 0;
  uint64_t late = 0;
  std::string participant;  // DDS participant GUID, hex
  uint32_t matched_readers = 0;
  uint32_t matched_writers = 0;
};

// Wall clock (CLOCK_REALTIME) in nanoseconds since the Unix epoch, for latency stamps only.
int64_t WallNowNs();

}  // namespace h2r
