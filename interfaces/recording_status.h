// RecordingStatus, the C++ mirror of h2r.idl's type of that name (as messages.h mirrors the
// rest): what became of one episode's recording file. Only the recorder, the study and the topic
// table use it, so it lives apart from messages.h.
#pragma once

#include <cstdint>
#include <string>

namespace h2r {

struct RecordingStatus {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  bool ok = true;
  bool closed = false;
  std::string path;
  std::string error;
  uint64_t messages = 0;
  std::string recorder;
};

}  // namespace h2r
