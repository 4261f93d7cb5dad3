#include "bus/topics.h"

#include <cstring>
#include <type_traits>

#include "dds/dds.h"
#include "dds/ddsi/ddsi_cdrstream.h"
#include "h2r.h"
#include "interruption.h"
#include "recording_status.h"
#include "watch_progress.h"

extern "C" const char kH2rIdlText[];  // generated from h2r.idl by CMake

namespace h2r::bus {
namespace {

// --- conversions between the C++ mirrors and the idlc C structs ------------------------------
// Field names are identical on both sides, so each struct is one list of field names.

#define H2R_DECLARE_CONVERT(Cpp, C) \
  void ToC(const Cpp& in, C& out);  \
  void FromC(const C& in, Cpp& out);

H2R_DECLARE_CONVERT(Vec3, h2r_Vec3)
H2R_DECLARE_CONVERT(Quat, h2r_Quat)
H2R_DECLARE_CONVERT(Pose, h2r_Pose)
H2R_DECLARE_CONVERT(Rgba, h2r_Rgba)
H2R_DECLARE_CONVERT(Correction, h2r_Correction)
H2R_DECLARE_CONVERT(JointState, h2r_JointState)
H2R_DECLARE_CONVERT(GripperState, h2r_GripperState)
H2R_DECLARE_CONVERT(BodyState, h2r_BodyState)
H2R_DECLARE_CONVERT(ObjectInfo, h2r_ObjectInfo)
H2R_DECLARE_CONVERT(PlaceInfo, h2r_PlaceInfo)
H2R_DECLARE_CONVERT(RobotPlan, h2r_RobotPlan)
H2R_DECLARE_CONVERT(CameraIntrinsics, h2r_CameraIntrinsics)
H2R_DECLARE_CONVERT(TokenMapping, h2r_TokenMapping)
H2R_DECLARE_CONVERT(RankedCorrection, h2r_RankedCorrection)

// Strings: the C side owns a dds_alloc'ed copy.
void ToC(const std::string& in, char*& out) { out = dds_string_dup(in.c_str()); }
void FromC(char* const& in, std::string& out) { out = in ? in : ""; }

// Numbers and booleans: same type on both sides.
template <typename A>
  requires std::is_arithmetic_v<A>
void ToC(const A& in, A& out) {
  out = in;
}
template <typename A>
  requires std::is_arithmetic_v<A>
void FromC(const A& in, A& out) {
  out = in;
}

// Enumerations: same order on both sides (messages.h mirrors h2r.idl).
template <typename E, typename CE>
  requires std::is_enum_v<E> && std::is_enum_v<CE>
void ToC(const E& in, CE& out) {
  out = static_cast<CE>(static_cast<int>(in));
}
template <typename E, typename CE>
  requires std::is_enum_v<E> && std::is_enum_v<CE>
void FromC(const CE& in, E& out) {
  out = static_cast<E>(static_cast<int>(in));
}

// Sequences: every idlc sequence is {_maximum, _length, _buffer, _release}.
template <typename T, typename Seq>
  requires requires(Seq s) { s._buffer; s._length; }
void ToC(const std::vector<T>& in, Seq& out) {
  using Elem = std::remove_pointer_t<decltype(out._buffer)>;
  out._maximum = out._length = static_cast<uint32_t>(in.size());
  out._release = true;
  out._buffer = nullptr;
  if (in.empty()) return;
  out._buffer = static_cast<Elem*>(dds_alloc(sizeof(Elem) * in.size()));
  // Numbers (camera pixels, 230 KB a frame) as one block: element by element cost the
  // publisher 160 us a frame, 14 % of both cores at 1,700 frames/s.
  if constexpr (std::is_arithmetic_v<T> && std::is_same_v<T, Elem>) {
    std::memcpy(out._buffer, in.data(), sizeof(Elem) * in.size());
    return;
  }
  std::memset(static_cast<void*>(out._buffer), 0, sizeof(Elem) * in.size());
  for (size_t i = 0; i < in.size(); ++i) ToC(in[i], out._buffer[i]);
}
template <typename T, typename Seq>
  requires requires(Seq s) { s._buffer; s._length; }
void FromC(const Seq& in, std::vector<T>& out) {
  using Elem = std::remove_pointer_t<decltype(in._buffer)>;
  if constexpr (std::is_arithmetic_v<T> && std::is_same_v<T, std::remove_cv_t<Elem>>) {
    out.assign(in._buffer, in._buffer + in._length);
    return;
  }
  out.resize(in._length);
  for (uint32_t i = 0; i < in._length; ++i) FromC(in._buffer[i], out[i]);
}

#define H2R_TO_C(f) ToC(in.f, out.f);
#define H2R_FROM_C(f) FromC(in.f, out.f);
#define H2R_DEFINE_CONVERT(Cpp, C, FIELDS)                  \
  void ToC(const Cpp& in, C& out) { FIELDS(H2R_TO_C) }      \
  void FromC(const C& in, Cpp& out) { FIELDS(H2R_FROM_C) }

#define VEC3(F) F(x) F(y) F(z)
#define QUAT(F) F(w) F(x) F(y) F(z)
#define POSE(F) F(position) F(orientation)
#define RGBA(F) F(r) F(g) F(b) F(a)
#define CORRECTION(F) F(kind) F(action) F(target_object) F(grasp) F(relation) F(target_place)
#define EPISODE_REQUEST(F)                                                                   \
  F(episode_id) F(sim_time_ns) F(study_id) F(scenario) F(mistake) F(seed) F(participant)    \
  F(case_number) F(simulator_id) F(correction_deadline_s) F(reminder_text) F(confusion)
#define EPISODE_STATUS(F) \
  F(episode_id) F(sim_time_ns) F(simulator_id) F(phase) F(paused) F(detail)
#define EPISODE_OUTCOME(F)                                                                   \
  F(episode_id) F(sim_time_ns) F(simulator_id) F(success) F(reason) F(detail)               \
  F(reminder_received) F(alert_sim_time_s) F(correction_received) F(correction_applied)     \
  F(applied) F(latency_ms) F(sim_duration_s) F(wall_duration_s) F(served_by)
#define JOINT_STATE(F) F(name) F(position) F(velocity) F(effort)
#define GRIPPER_STATE(F) F(opening) F(closed) F(held_object)
#define BODY_STATE(F) F(name) F(mesh) F(color) F(scale) F(pose) F(label)
#define OBJECT_INFO(F) \
  F(id) F(category) F(color) F(shape) F(size) F(pose) F(extents) F(label)
#define PLACE_INFO(F) F(id) F(kind) F(pose) F(extents)
#define ROBOT_PLAN(F) F(action) F(target_object) F(grasp) F(relation) F(target_place)
#define WORLD_STATE(F)                                                                       \
  F(episode_id) F(sim_time_ns) F(seq) F(scenario) F(seed) F(phase) F(paused) F(joints)      \
  F(gripper) F(end_effector) F(bodies) F(objects) F(places) F(plan)
#define CAMERA_INTRINSICS(F) F(fx) F(fy) F(cx) F(cy) F(width) F(height)
#define CAMERA_IMAGE(F)                                                                      \
  F(episode_id) F(sim_time_ns) F(world_seq) F(camera) F(width) F(height) F(encoding)        \
  F(step) F(data) F(intrinsics) F(camera_pose)
#define SEGMENTATION_IMAGE(F)                                                                \
  F(episode_id) F(sim_time_ns) F(world_seq) F(camera) F(width) F(height) F(labels)          \
  F(label_names)
#define REMINDER(F) \
  F(episode_id) F(sim_time_ns) F(published_wall_ns) F(participant) F(text) F(language)
#define INTERRUPTION(F) \
  F(episode_id) F(sim_time_ns) F(published_wall_ns) F(participant) F(frame_world_seq) F(cause)
#define HUMAN_ANNOTATION(F)                                                                  \
  F(episode_id) F(sim_time_ns) F(participant) F(mistake) F(grid_cols) F(grid_rows)          \
  F(focus_cells) F(focus_object) F(expected) F(reaction_time_s)
#define TRUST_REPORT(F)                                                                      \
  F(episode_id) F(sim_time_ns) F(participant) F(phase) F(level) F(scenario) F(mistake)      \
  F(case_number)
#define TRUST_ESTIMATE(F)                                                                    \
  F(episode_id) F(sim_time_ns) F(participant) F(mean) F(variance) F(alpha) F(beta)          \
  F(reports) F(last_level)
#define TOKEN_MAPPING(F) F(word) F(mapped_to)
#define REMINDER_ENCODING(F)                                                                 \
  F(episode_id) F(sim_time_ns) F(reminder_wall_ns) F(status) F(status_detail) F(tokens)     \
  F(unknown_words) F(question) F(model_version) F(served_by)
#define ATTENTION_MAP(F)                                                                     \
  F(episode_id) F(sim_time_ns) F(reminder_wall_ns) F(status) F(status_detail)               \
  F(image_sim_time_ns) F(image_world_seq) F(grid_cols) F(grid_rows) F(attention1)           \
  F(attention2) F(peak_cell) F(mistake_probs) F(correction_probs) F(fused)                  \
  F(model_version) F(served_by) F(intrinsics) F(camera_pose) F(argument_probs)             \
  F(target_attention)
#define RANKED_CORRECTION(F) F(correction) F(probability)
#define CORRECTION_COMMAND(F)                                                                \
  F(episode_id) F(sim_time_ns) F(reminder_wall_ns) F(status) F(reason) F(choice)            \
  F(probability) F(alternatives) F(served_by)
#define SERVICE_HEARTBEAT(F)                                                                 \
  F(instance) F(service) F(version) F(host) F(pid) F(wall_ns) F(stopping) F(busy_episode)   \
  F(dropped) F(late) F(participant) F(matched_readers) F(matched_writers)
#define RECORDING_STATUS(F)                                                                  \
  F(episode_id) F(sim_time_ns) F(ok) F(closed) F(path) F(error) F(messages) F(recorder)
#define WATCH_PROGRESS(F)                                                                    \
  F(episode_id) F(sim_time_ns) F(quiet_until_sim_ns) F(reminders_sent) F(watcher)

H2R_DEFINE_CONVERT(Vec3, h2r_Vec3, VEC3)
H2R_DEFINE_CONVERT(Quat, h2r_Quat, QUAT)
H2R_DEFINE_CONVERT(Pose, h2r_Pose, POSE)
H2R_DEFINE_CONVERT(Rgba, h2r_Rgba, RGBA)
H2R_DEFINE_CONVERT(Correction, h2r_Correction, CORRECTION)
H2R_DEFINE_CONVERT(JointState, h2r_JointState, JOINT_STATE)
H2R_DEFINE_CONVERT(GripperState, h2r_GripperState, GRIPPER_STATE)
H2R_DEFINE_CONVERT(BodyState, h2r_BodyState, BODY_STATE)
H2R_DEFINE_CONVERT(ObjectInfo, h2r_ObjectInfo, OBJECT_INFO)
H2R_DEFINE_CONVERT(PlaceInfo, h2r_PlaceInfo, PLACE_INFO)
H2R_DEFINE_CONVERT(RobotPlan, h2r_RobotPlan, ROBOT_PLAN)
H2R_DEFINE_CONVERT(CameraIntrinsics, h2r_CameraIntrinsics, CAMERA_INTRINSICS)
H2R_DEFINE_CONVERT(TokenMapping, h2r_TokenMapping, TOKEN_MAPPING)
H2R_DEFINE_CONVERT(RankedCorrection, h2r_RankedCorrection, RANKED_CORRECTION)
H2R_DEFINE_CONVERT(EpisodeRequest, h2r_EpisodeRequest, EPISODE_REQUEST)
H2R_DEFINE_CONVERT(EpisodeStatus, h2r_EpisodeStatus, EPISODE_STATUS)
H2R_DEFINE_CONVERT(EpisodeOutcome, h2r_EpisodeOutcome, EPISODE_OUTCOME)
H2R_DEFINE_CONVERT(WorldState, h2r_WorldState, WORLD_STATE)
H2R_DEFINE_CONVERT(CameraImage, h2r_CameraImage, CAMERA_IMAGE)
H2R_DEFINE_CONVERT(SegmentationImage, h2r_SegmentationImage, SEGMENTATION_IMAGE)
H2R_DEFINE_CONVERT(Reminder, h2r_Reminder, REMINDER)
H2R_DEFINE_CONVERT(HumanAnnotation, h2r_HumanAnnotation, HUMAN_ANNOTATION)
H2R_DEFINE_CONVERT(TrustReport, h2r_TrustReport, TRUST_REPORT)
H2R_DEFINE_CONVERT(TrustEstimate, h2r_TrustEstimate, TRUST_ESTIMATE)
H2R_DEFINE_CONVERT(ReminderEncoding, h2r_ReminderEncoding, REMINDER_ENCODING)
H2R_DEFINE_CONVERT(AttentionMap, h2r_AttentionMap, ATTENTION_MAP)
H2R_DEFINE_CONVERT(CorrectionCommand, h2r_CorrectionCommand, CORRECTION_COMMAND)
H2R_DEFINE_CONVERT(ServiceHeartbeat, h2r_ServiceHeartbeat, SERVICE_HEARTBEAT)
H2R_DEFINE_CONVERT(Interruption, h2r_Interruption, INTERRUPTION)
H2R_DEFINE_CONVERT(RecordingStatus, h2r_RecordingStatus, RECORDING_STATUS)
H2R_DEFINE_CONVERT(WatchProgress, h2r_WatchProgress, WATCH_PROGRESS)

// --- the table ---------------------------------------------------------------------------

template <typename T, typename C>
TopicInfo MakeTopic(std::string_view name, std::string_view type_name,
                    const dds_topic_descriptor_t* desc, Qos qos) {
  return TopicInfo{
      name, type_name, qos, desc,
      []() -> void* { return new T(); },
      [](void* p) { delete static_cast<T*>(p); },
      [](const void* p) -> void* { return new T(*static_cast<const T*>(p)); },
      [](const void* cpp, void* c) { ToC(*static_cast<const T*>(cpp), *static_cast<C*>(c)); },
      [](const void* c, void* cpp) { FromC(*static_cast<const C*>(c), *static_cast<T*>(cpp)); },
  };
}

}  // namespace

#define H2R_TOPIC(T, qos)                                                                \
  template <>                                                                            \
  const TopicInfo& Topic<T>() {                                                          \
    static const TopicInfo info =                                                        \
        MakeTopic<T, h2r_##T>("h2r/" #T, "h2r::" #T, &h2r_##T##_desc, qos);              \
    return info;                                                                         \
  }

H2R_TOPIC(EpisodeRequest, Qos::kControl)
H2R_TOPIC(EpisodeStatus, Qos::kControl)
H2R_TOPIC(EpisodeOutcome, Qos::kControl)
H2R_TOPIC(WorldState, Qos::kState)
H2R_TOPIC(CameraImage, Qos::kSensor)
H2R_TOPIC(SegmentationImage, Qos::kSensor)
H2R_TOPIC(Reminder, Qos::kControl)
H2R_TOPIC(HumanAnnotation, Qos::kControl)
H2R_TOPIC(TrustReport, Qos::kControl)
H2R_TOPIC(TrustEstimate, Qos::kControl)
H2R_TOPIC(ReminderEncoding, Qos::kControl)
H2R_TOPIC(AttentionMap, Qos::kControl)
H2R_TOPIC(CorrectionCommand, Qos::kControl)
H2R_TOPIC(ServiceHeartbeat, Qos::kLiveness)
H2R_TOPIC(Interruption, Qos::kControl)
H2R_TOPIC(RecordingStatus, Qos::kControl)
H2R_TOPIC(WatchProgress, Qos::kControl)

const std::vector<const TopicInfo*>& AllTopics() {
  static const std::vector<const TopicInfo*> all = {
      &Topic<EpisodeRequest>(),   &Topic<EpisodeStatus>(),     &Topic<EpisodeOutcome>(),
      &Topic<WorldState>(),       &Topic<CameraImage>(),       &Topic<SegmentationImage>(),
      &Topic<Reminder>(),         &Topic<HumanAnnotation>(),   &Topic<TrustReport>(),
      &Topic<TrustEstimate>(),    &Topic<ReminderEncoding>(),  &Topic<AttentionMap>(),
      &Topic<CorrectionCommand>(), &Topic<ServiceHeartbeat>(), &Topic<Interruption>(),
      &Topic<RecordingStatus>(),  &Topic<WatchProgress>()};
  return all;
}

const TopicInfo* FindTopic(std::string_view name) {
  for (const TopicInfo* t : AllTopics()) {
    if (t->name == name) return t;
  }
  return nullptr;
}

namespace {

// XCDR2 little-endian encapsulation identifiers (DDS-XTypes 7.6.3.1.2).
constexpr uint8_t kDelimitedCdr2Le = 0x09;
constexpr uint8_t kDelimitedCdr2Be = 0x08;
constexpr uint8_t kCdr2Le = 0x07;
constexpr uint8_t kCdr2Be = 0x06;
constexpr uint8_t kCdrLe = 0x01;
constexpr uint8_t kCdrBe = 0x00;

// A zeroed C sample that frees its contents on destruction.
class CSample {
 public:
  explicit CSample(const dds_topic_descriptor_t* desc)
      : desc_(desc), data_(dds_alloc(desc->m_size)) {
    std::memset(data_, 0, desc->m_size);
  }
  ~CSample() { dds_sample_free(data_, desc_, DDS_FREE_ALL); }
  CSample(const CSample&) = delete;
  CSample& operator=(const CSample&) = delete;
  void* get() { return data_; }

 private:
  const dds_topic_descriptor_t* desc_;
  void* data_;
};

}  // namespace

std::vector<uint8_t> SerializeCdr(const TopicInfo& topic, const void* cpp) {
  CSample c(topic.descriptor);
  topic.to_c(cpp, c.get());
  // The encoding Cyclone uses for the type: XCDR1 for @final types, XCDR2 otherwise.
  const uint32_t xcdr = dds_stream_minimum_xcdr_version(topic.descriptor->m_ops);
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, xcdr);
  dds_stream_writeLE(&os, static_cast<const char*>(c.get()), topic.descriptor->m_ops);
  const uint32_t payload = os.x.m_index;
  const uint32_t padding = (4 - payload % 4) % 4;
  std::vector<uint8_t> out(4 + payload + padding, 0);
  enum ddsi_sertype_extensibility ext = DDSI_SERTYPE_EXT_FINAL;
  dds_stream_extensibility(topic.descriptor->m_ops, &ext);
  out[1] = xcdr == 1 ? kCdrLe : ext == DDSI_SERTYPE_EXT_FINAL ? kCdr2Le : kDelimitedCdr2Le;
  out[3] = static_cast<uint8_t>(padding);
  std::memcpy(out.data() + 4, os.x.m_buffer, payload);
  dds_ostreamLE_fini(&os);
  return out;
}

bool DeserializeCdrToC(const TopicInfo& topic, std::span<const uint8_t> cdr, void* c_sample,
                       std::string* error) {
  auto fail = [&](std::string why) {
    if (error) *error = std::string(topic.type_name) + ": " + why;
    return false;
  };
  if (cdr.size() < 4) return fail("CDR shorter than its 4-byte header");
  const uint8_t id = cdr[1];
  uint32_t xcdr_version;
  bool big_endian;
  switch (id) {
    case kDelimitedCdr2Le: case kCdr2Le: xcdr_version = 2; big_endian = false; break;
    case kDelimitedCdr2Be: case kCdr2Be: xcdr_version = 2; big_endian = true; break;
    case kCdrLe: xcdr_version = 1; big_endian = false; break;
    case kCdrBe: xcdr_version = 1; big_endian = true; break;
    default: return fail("unknown CDR encapsulation 0x" + std::to_string(id));
  }
  if (cdr[0] != 0) return fail("unknown CDR encapsulation header");
  const uint32_t padding = cdr[3] & 0x3;
  if (cdr.size() - 4 < padding) return fail("CDR padding larger than the payload");
  const uint32_t size = static_cast<uint32_t>(cdr.size() - 4 - padding);
  // Normalize (bounds-check and byte-swap) a private copy before reading it.
  std::vector<char> data(cdr.begin() + 4, cdr.begin() + 4 + size);
  uint32_t offset = 0;
  const bool bswap = big_endian != (DDSRT_ENDIAN == DDSRT_BIG_ENDIAN);
  if (dds_stream_normalize_data(data.data(), &offset, size, bswap, xcdr_version,
                                topic.descriptor->m_ops) == nullptr) {
    return fail("malformed CDR payload (" + std::to_string(size) + " bytes)");
  }
  dds_istream_t is;
  dds_istream_init(&is, size, data.data(), xcdr_version);
  dds_stream_read(&is, static_cast<char*>(c_sample), topic.descriptor->m_ops);
  dds_istream_fini(&is);
  return true;
}

bool DeserializeCdr(const TopicInfo& topic, std::span<const uint8_t> cdr, void* cpp,
                    std::string* error) {
  CSample c(topic.descriptor);
  if (!DeserializeCdrToC(topic, cdr, c.get(), error)) return false;
  topic.from_c(c.get(), cpp);
  return true;
}

std::string_view IdlText() { return kH2rIdlText; }

}  // namespace h2r::bus
