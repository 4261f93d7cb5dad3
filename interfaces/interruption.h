// The C++ mirror of h2r.idl's Interruption (a person stopped the robot), the way messages.h
// mirrors the other types; in a header of its own so that adding it did not rebuild every
// target that includes messages.h. Field for field the same as the IDL.
#pragma once

#include <cstdint>
#include <string>

#include "messages.h"

namespace h2r {

struct Interruption {
  std::string episode_id;
  int64_t sim_time_ns = 0;
  int64_t published_wall_ns = 0;
  std::string participant;
  uint64_t frame_world_seq = 0;
  std::string cause;
};

}  // namespace h2r
