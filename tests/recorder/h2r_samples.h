// Test fixture: a handful of real Cyclone-serialized samples of h2r types, each with the values
// a decoder must find in it (as JSON, field names as in interfaces/h2r.idl, enums as numbers).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cyclone_cdr.h"

namespace h2r::recorder::testing {

struct RecordedSample {
  std::string topic;      ///< DDS topic name, used as the MCAP channel topic
  std::string type_name;  ///< fully qualified IDL type, used as the MCAP schema name
  std::vector<uint8_t> cdr;
  uint64_t log_time = 0;  ///< ns
  nlohmann::json expected;
};

/// 12 samples over 5 topics (Reminder, CorrectionCommand, WorldState, CameraImage, AttentionMap),
/// in log-time order.
std::vector<RecordedSample> MakeH2rSamples(CycloneCdr& cdr);

/// The text of interfaces/h2r.idl (the schema every recording carries).
std::string H2rIdlText();

}  // namespace h2r::recorder::testing
