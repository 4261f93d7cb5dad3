// `h2r info`, `h2r recover`, `h2r score`, `h2r replay`: the recordings side of the front end.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bus/security.h"
#include "score.h"

namespace h2r::front {

int RunInfo(const std::string& path, bool json);
int RunRecover(const std::string& in, const std::string& out);

// The .mcap files directly in `dir`, sorted by name (none when it is not a folder).
std::vector<std::string> McapFilesIn(const std::string& dir);

// Every episode record held in `paths` (files, or directories of .mcap files). False with
// *error naming the file and what is wrong when a recording cannot be read.
bool LoadRecords(const std::vector<std::string>& paths, std::vector<EpisodeRecord>* records,
                 std::string* error);
// A recording that could not be read, and why.
struct SkippedFile {
  std::string file;
  std::string error;
};
// As above, but a file that cannot be read whole is skipped (listed in *skipped, none of its
// messages used) instead of failing the whole set. False with *error only when `paths` name
// nothing to read.
bool LoadRecords(const std::vector<std::string>& paths, std::vector<EpisodeRecord>* records,
                 std::vector<SkippedFile>* skipped, std::string* error);
// Scores what can be read; names each skipped file on stderr (and under "skipped" with --json);
// exits 1 when any file was skipped, 2 when nothing could be read.
int RunScore(const std::vector<std::string>& paths, bool json);

struct ReplayOptions {
  std::vector<std::string> files;
  double rate = 1.0;            // 0: as fast as possible
  std::string topics;           // regex of topics to publish ("" : all)
  std::string exclude;          // regex of topics to leave out
  double start_offset_s = 0;    // skip this much of the start of each file
  bool loop = false;
  uint32_t domain = 0;
  bus::Security security;       // --secure DIR: publish under the PKI's "replay" identity
};
int RunReplay(const ReplayOptions& options);

// When each message of a paced replay is due: its offset from the file's first message, divided
// by the rate, after the moment the first one was due. A message that goes out more than
// kKeepGapsAfterNs late (a slow write of a large frame, or the machine stalled the replay)
// moves the rest of the schedule by its lateness: the gaps are kept, not the clock, so one late
// message costs one gap instead of every gap until the replay has caught up with a burst sent
// back to back. The replay ends that much later. Times in ns of any one clock.
class ReplaySchedule {
 public:
  static constexpr int64_t kKeepGapsAfterNs = 50'000;

  explicit ReplaySchedule(double rate) : rate_(rate) {}
  // The moment the message at `offset_ns` is due; the first call anchors the schedule at
  // `now_ns`.
  int64_t Due(int64_t offset_ns, int64_t now_ns);
  // The message due at `due_ns` went out at `sent_ns`.
  void Sent(int64_t due_ns, int64_t sent_ns);

 private:
  double rate_;
  int64_t start_ns_ = -1;
};

}  // namespace h2r::front
