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
  std::optional<HumanAnnotation> annotation;
  std::optional<ReminderEncoding> encoding;
  std::optional<AttentionMap> attention;
  std::optional<CorrectionCommand> correction;
  std::vector<TrustReport> trust;
  std::string failure;  // why the study could not run it ("" when it ran)
};

// Groups messages by episode id, keeping the first of each kind (the trust reports all).
class EpisodeCollector final {
 public:
  void Add(const EpisodeRequest& m) { Get(m.episode_id).request = m; }
  void Add(const EpisodeOutcome& m) { SetOnce(Get(m.episode_id).outcome, m); }
  void Add(const Reminder& m) { SetOnce(Get(m.episode_id).reminder, m); }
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

// One episode as report.json lists it.
nlohmann::json EpisodeJson(const EpisodeRecord& r);
// Study-wide figures and the same per scenario x mistake under "by_case".
nlohmann::json Metrics(const std::vector<EpisodeRecord>& records);
// {"episodes": [...], "metrics": {...}}, episodes in episode-id order.
nlohmann::json Score(const std::vector<EpisodeRecord>& records);

// True when the attention peak falls in the person's focus region.
std::optional<bool> AttentionTransferred(const EpisodeRecord& r);

// Linear-interpolated percentile (q in [0, 100]) of `v`; NaN when empty.
double Percentile(std::vector<double> v, double q);

}  // namespace h2r::front
