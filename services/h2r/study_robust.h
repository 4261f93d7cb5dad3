// What keeps `h2r study` going and honest when things fail: its settings checked before
// anything starts, its state saved for `--resume`, the episodes a restart or a stall disturbed
// run again under attempt ids, and recordings settled at the end. The loop that uses these is
// RunStudy (study.cpp); how it behaves is in docs/robustness.md.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "score.h"
#include "study.h"

namespace h2r::front {

// False with *error ("--correction-deadline must be > 0 s, got -5") for settings that cannot
// make a study: non-finite or non-positive times, an episode timeout shorter than the
// correction deadline, a stall timeout shorter than the heartbeat loss, and so on.
bool CheckStudyOptions(const StudyOptions& options, std::string* error);

// The bus id of attempt `attempt` (1, 2, ...) of the planned episode `episode_id`: the id
// itself for the first, "<id>-attempt<n>" for a rerun (the services that saw the first attempt
// keep its state under its id; a rerun is a fresh episode with the same seed).
std::string AttemptId(const std::string& episode_id, int attempt);

// The settings of a study as saved in DIR/study.json, and back. LoadStudyJson fills `options`
// (out_dir, domain, launch and services are left as given) and the restarts and runs recorded
// so far; false with *error when the file is missing or not one of ours.
nlohmann::json SettingsJson(const StudyOptions& options);
bool LoadStudyJson(const std::string& dir, StudyOptions* options, nlohmann::json* restarts,
                   nlohmann::json* runs, std::string* error);
// Writes DIR/study.json durably (temporary name, sync, rename).
bool SaveStudyJson(const StudyOptions& options, const nlohmann::json& restarts,
                   const nlohmann::json& runs, std::string* error);

// What an earlier run of a study left: for each planned episode, whether it is done (its
// recording is whole under its final name and holds the outcome and the trust report after it)
// and which attempt it was.
struct PriorEpisode {
  int attempt = 0;        // of the done recording; 0: not done
  EpisodeRecord record;   // its record, request relabelled to the planned id
  std::string recording;  // file name under recordings/
};
struct PriorRun {
  std::map<std::string, PriorEpisode> done;  // by planned id
  std::map<std::string, int> last_attempt;   // highest attempt seen in any file, by planned id
  std::vector<std::string> damaged;          // recordings that could not be read ("file: why")
};
PriorRun ScanRecordings(const std::string& recordings_dir, const std::vector<EpisodeRequest>& plan);

// True when a record is a finished episode worth keeping: an outcome, and a trust report after
// it when `need_trust_after`.
bool EpisodeComplete(const EpisodeRecord& record, bool need_trust_after);

// Leaves in recordings/ exactly one file per episode, the attempt the report uses
// (`kept`: planned id -> file name): every other recording or .part of a planned episode
// (superseded attempts, files of killed recorders) is moved to recordings/aborted/. Returns
// "from -> to" for each file moved.
std::vector<std::string> SettleRecordings(const std::string& recordings_dir,
                                          const std::vector<EpisodeRequest>& plan,
                                          const std::map<std::string, std::string>& kept);

}  // namespace h2r::front
