// The plan of a study with people at the console: which episodes each participant's place
// (slot) holds, in order. `h2r study --console` writes it (console_plan.json) and h2r-console
// reads it, so it lives here and in neither service's folder.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "messages.h"

namespace h2r::participant {

// One participant's place in the study: the episodes the study assigns to them, in order.
struct Slot {
  std::string participant;            // the planned id ("p001"); replaced by an entered one
  std::vector<EpisodeRequest> episodes;
};

// The study's plan as `h2r study --console` writes it (console_plan.json):
// {"study_id": "...", "slots": [{"participant": "p001", "episodes": [{"episode_id", "scenario",
// "mistake", "seed", "case_number", "correction_deadline_s"}, ...]}, ...]}.
bool PlanFromJson(const nlohmann::json& j, std::vector<Slot>* slots, std::string* error);
nlohmann::json PlanToJson(const std::string& study_id, const std::vector<Slot>& slots);

// A participant id a person may enter: 1-32 letters, digits, '_' or '-'.
bool ValidParticipantId(const std::string& id);

}  // namespace h2r::participant
