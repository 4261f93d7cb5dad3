// The study's episodes and metrics, computed one way for both a live study (from the
// messages it heard) and `h2r score` (from recordings): what goes in, the same numbers out.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "messages.h"

namespace h2r::front {

// Everything the study knows of one episode.
struct EpisodeRecord {
  std::optional<EpisodeRequest> request;
  std::optional<EpisodeOutcome> outcome;
  std::optional<Reminder> reminder;
  std::optional<Reminder> answer;  // the person's answer when the robot asked (a second Reminder)
  std::optional<HumanAnnotation> annotation;
  std::optional<ReminderEncoding> encoding;
  std::optional<AttentionMap> attention;
  std::optional<CorrectionCommand> correction;
  std::vector<TrustReport> trust;
  std::string failure;  // why the study could not run it ("" when it ran)
  std::string failure_reason;  // report.json's reason when `failure` is set ("" : "not_run")
};

// Groups messages by episode id, keeping the first of each kind (the trust reports all).
class EpisodeCollector final {
 public:
  void Add(const EpisodeRequest& m) { Get(m.episode_id).request = m; }
  // An outcome counts only from the simulator the episode was given to, when it was given to
  // one (defence in depth: another publisher's outcome is not the episode's). False: ignored.
  bool Add(const EpisodeOutcome& m) {
    EpisodeRecord& r = Get(m.episode_id);
    if (r.request && !r.request->simulator_id.empty() && m.simulator_id != r.request->simulator_id) {
      return false;
    }
    SetOnce(r.outcome, m);
    return true;
  }
  // The first reminder is the person's; a different one after it answers the robot's question.
  void Add(const Reminder& m) {
    EpisodeRecord& r = Get(m.episode_id);
    if (!r.reminder) {
      r.reminder = m;
    } else if (m.text != r.reminder->text || m.published_wall_ns != r.reminder->published_wall_ns) {
      SetOnce(r.answer, m);
    }
  }
  void Add(const HumanAnnotation& m) { SetOnce(Get(m.episode_id).annotation, m); }
  void Add(const ReminderEncoding& m) { SetOnce(Get(m.episode_id).encoding, m); }
  void Add(const AttentionMap& m) { SetOnce(Get(m.episode_id).attention, m); }
  void Add(const CorrectionCommand& m) { SetOnce(Get(m.episode_id).correction, m); }
  void Add(const TrustReport& m) { Get(m.episode_id).trust.push_back(m); }

  EpisodeRecord& Get(const std::string& episode_id) { return records_[episode_id]; }
  const EpisodeRecord* Find(const std::string& episode_id) const;
  // Records in the order given (ids not seen are skipped), or all in id order.
  std::vector<EpisodeRecord> Records(const std::vector<std::string>& order = {}) const;

 private:
  template <typename T>
  static void SetOnce(std::optional<T>& slot, const T& m) {
    if (!slot) slot = m;
  }
  std::map<std::string, EpisodeRecord> records_;
};

// Whether the episode ran (its figures count): it did unless the study never started it
// ("not_run"), stopped it half way ("interrupted") or could not keep its recording
// ("recording_lost": `h2r study --resume` runs it again).
bool Ran(const EpisodeRecord& r);
// One episode as report.json lists it.
nlohmann::json EpisodeJson(const EpisodeRecord& r);
// Study-wide figures of the episodes that ran, the same per scenario x mistake under "by_case",
// and the ids of those that did not under "not_run".
nlohmann::json Metrics(const std::vector<EpisodeRecord>& records);
// {"episodes": [...], "metrics": {...}}, episodes in episode-id order.
nlohmann::json Score(const std::vector<EpisodeRecord>& records);

// True when the attention peak falls in the person's focus region.
std::optional<bool> AttentionTransferred(const EpisodeRecord& r);

// True when the corrector chose (status OK) the correction the person expected; nullopt when
// the episode has no annotation (no mistake) or no correction.
std::optional<bool> CorrectionAsExpected(const EpisodeRecord& r);

// The A/B comparison of two recording sets of the same episodes (`h2r score --compare A B`):
// {"a": {path, versions, metrics}, "b": {...}, "episodes": [{episode_id, case, a: {...},
// b: {...}, differs}], "summary": {episodes_in_both, only_a, only_b, differing}}. Each side's
// episode entry holds what that set's services did: encoding status, attention peak and
// whether it fell on the person's focus, the correction and whether it is the expected one,
// its probability, and the outcome when the set has one (a live study's; an offline replay
// of the correction path has none, the robot never moved). `served_by` names the versions.
// `differs` compares only what both sets decided: peak cell, correction and, when both have
// one, the outcome.
nlohmann::json Compare(const std::vector<EpisodeRecord>& a, const std::vector<EpisodeRecord>& b,
                       const std::string& a_name, const std::string& b_name);
// The comparison as a Markdown table with a summary.
std::string CompareMarkdown(const nlohmann::json& compare);
// `h2r score --compare A B`: loads both (files or directories), prints the table or JSON.
int RunCompare(const std::string& a, const std::string& b, bool json);

// Linear-interpolated percentile (q in [0, 100]) of `v`; NaN when empty.
double Percentile(std::vector<double> v, double q);

}  // namespace h2r::front
