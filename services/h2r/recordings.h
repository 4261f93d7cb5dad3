// `h2r info`, `h2r recover`, `h2r score`, `h2r replay`: the recordings side of the front end.
#pragma once

#include <string>
#include <vector>

#include "score.h"

namespace h2r::front {

int RunInfo(const std::string& path, bool json);
int RunRecover(const std::string& in, const std::string& out);

// Every episode record held in `paths` (files, or directories of .mcap files). False with
// *error naming the file and what is wrong when a recording cannot be read.
bool LoadRecords(const std::vector<std::string>& paths, std::vector<EpisodeRecord>* records,
                 std::string* error);
int RunScore(const std::vector<std::string>& paths, bool json);

struct ReplayOptions {
  std::vector<std::string> files;
  double rate = 1.0;            // 0: as fast as possible
  std::string topics;           // regex of topics to publish ("" : all)
  std::string exclude;          // regex of topics to leave out
  double start_offset_s = 0;    // skip this much of the start of each file
  bool loop = false;
  uint32_t domain = 0;
};
int RunReplay(const ReplayOptions& options);

}  // namespace h2r::front
