#include "participant/console_plan.h"

#include <algorithm>

namespace h2r::participant {

bool ValidParticipantId(const std::string& id) {
  if (id.empty() || id.size() > 32) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-';
  });
}

bool PlanFromJson(const nlohmann::json& j, std::vector<Slot>* slots, std::string* error) {
  if (!j.is_object() || !j.contains("slots") || !j["slots"].is_array()) {
    *error = "plan: an object with \"slots\" (an array) expected";
    return false;
  }
  const std::string study_id = j.value("study_id", "s1");
  for (size_t i = 0; i < j["slots"].size(); ++i) {
    const auto& s = j["slots"][i];
    const std::string where = "plan: slots[" + std::to_string(i) + "]";
    if (!s.is_object() || !s.contains("participant") || !s["participant"].is_string() ||
        !s.contains("episodes") || !s["episodes"].is_array() || s["episodes"].empty()) {
      *error = where + ": needs \"participant\" (a string) and \"episodes\" (a non-empty array)";
      return false;
    }
    Slot slot;
    slot.participant = s["participant"].get<std::string>();
    if (!ValidParticipantId(slot.participant)) {
      *error = where + ".participant: 1-32 letters, digits, '_' or '-'";
      return false;
    }
    for (size_t k = 0; k < s["episodes"].size(); ++k) {
      const auto& e = s["episodes"][k];
      const std::string ew = where + ".episodes[" + std::to_string(k) + "]";
      if (!e.is_object() || !e.contains("episode_id") || !e["episode_id"].is_string() ||
          !e.contains("scenario") || !e["scenario"].is_string() || !e.contains("mistake") ||
          !e["mistake"].is_string() || !e.contains("seed") || !e["seed"].is_number_unsigned()) {
        *error = ew + ": needs episode_id, scenario, mistake (strings) and seed (unsigned)";
        return false;
      }
      EpisodeRequest r;
      r.episode_id = e["episode_id"].get<std::string>();
      const auto sc = Parse<Scenario>(e["scenario"].get<std::string>());
      const auto mi = Parse<Mistake>(e["mistake"].get<std::string>());
      if (!sc || !mi) {
        *error = ew + ": unknown scenario or mistake";
        return false;
      }
      r.scenario = *sc;
      r.mistake = *mi;
      r.seed = e["seed"].get<uint64_t>();
      r.case_number = e.value("case_number", 0);
      r.correction_deadline_s = e.value("correction_deadline_s", 2.0);
      r.study_id = study_id;
      r.participant = slot.participant;
      slot.episodes.push_back(std::move(r));
    }
    slots->push_back(std::move(slot));
  }
  if (slots->empty()) {
    *error = "plan: no slots";
    return false;
  }
  return true;
}

nlohmann::json PlanToJson(const std::string& study_id, const std::vector<Slot>& slots) {
  nlohmann::json j = {{"study_id", study_id}, {"slots", nlohmann::json::array()}};
  for (const Slot& s : slots) {
    nlohmann::json eps = nlohmann::json::array();
    for (const EpisodeRequest& r : s.episodes) {
      eps.push_back({{"episode_id", r.episode_id},
                     {"scenario", Name(r.scenario)},
                     {"mistake", Name(r.mistake)},
                     {"seed", r.seed},
                     {"case_number", r.case_number},
                     {"correction_deadline_s", r.correction_deadline_s}});
    }
    j["slots"].push_back({{"participant", s.participant}, {"episodes", eps}});
  }
  return j;
}

}  // namespace h2r::participant
