// The topic table: for each message type its DDS topic name, IDL type name, QoS profile,
// idlc descriptor, and the conversions between the plain C++ struct, the idlc C struct and
// CDR bytes. Everything else in the bus is written once against this table.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "messages.h"

struct dds_topic_descriptor;

namespace h2r::bus {

// Named QoS profiles.
//  kControl: reliable, keep-all, volatile. Study control, the human's words, the robot's
//            understanding and corrections: nothing here may be lost.
//  kState:   reliable, keep-last 64 per episode. High-rate world state; a slow reader sees
//            the newest, and the recorder (which keeps up) sees all.
//  kSensor:  reliable, keep-last 8 per episode. Camera frames.
//  kLiveness: reliable, keep-last 1 per instance. Heartbeats.
enum class Qos { kControl, kState, kSensor, kLiveness };

struct TopicInfo {
  std::string_view name;       // DDS topic name, "h2r/WorldState"
  std::string_view type_name;  // IDL type name, "h2r::WorldState"
  Qos qos;
  const dds_topic_descriptor* descriptor;
  // Type-erased operations on the C++ struct (cpp) and the idlc C struct (c).
  void* (*new_cpp)();
  void (*delete_cpp)(void* cpp);
  void* (*clone_cpp)(const void* cpp);
  void (*to_c)(const void* cpp, void* c);    // c zeroed; allocates its contents with dds_alloc
  void (*from_c)(const void* c, void* cpp);
};

template <typename T>
const TopicInfo& Topic();

// Every topic of the system, in a fixed order.
const std::vector<const TopicInfo*>& AllTopics();
// The topic with this DDS name, or nullptr.
const TopicInfo* FindTopic(std::string_view name);

// CDR as on the wire and in recordings: 4-byte encapsulation header, then XCDR2 little endian.
std::vector<uint8_t> SerializeCdr(const TopicInfo& topic, const void* cpp);
template <typename T>
std::vector<uint8_t> SerializeCdr(const T& msg) {
  return SerializeCdr(Topic<T>(), &msg);
}
// Validates untrusted bytes and decodes them into *cpp. Returns false with the reason in
// *error for bytes that are not a valid sample of the topic's type.
bool DeserializeCdr(const TopicInfo& topic, std::span<const uint8_t> cdr, void* cpp,
                    std::string* error);
template <typename T>
bool DeserializeCdr(std::span<const uint8_t> cdr, T* msg, std::string* error) {
  return DeserializeCdr(Topic<T>(), cdr, msg, error);
}
// The same into the idlc C struct: `c_sample` is a zeroed sample of topic.descriptor, which
// the caller frees with dds_sample_free (also after a failure). Replay writes it as it is.
bool DeserializeCdrToC(const TopicInfo& topic, std::span<const uint8_t> cdr, void* c_sample,
                       std::string* error);

// The IDL text every recording carries as its schema (interfaces/h2r.idl, compiled in).
std::string_view IdlText();

}  // namespace h2r::bus
