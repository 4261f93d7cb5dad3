#include "encoder_core.h"

namespace h2r::encoder {

ReminderEncoding EncoderCore::Encode(const Reminder& reminder) const {
  ReminderEncoding e;
  e.episode_id = reminder.episode_id;
  e.sim_time_ns = reminder.sim_time_ns;
  e.reminder_wall_ns = reminder.published_wall_ns;
  e.served_by = served_by_;
  if (!model_) {
    e.status = Status::kNoModel;
    e.status_detail = "no model loaded";
    e.model_version = "none";
    return e;
  }
  model::Encoding enc = model_->Encode(reminder.text);
  e.status = enc.status;
  e.status_detail = enc.detail;
  e.tokens = std::move(enc.tokens);
  e.unknown_words = std::move(enc.unknown_words);
  e.question = std::move(enc.question);
  e.model_version = model_->Version();
  return e;
}

}  // namespace h2r::encoder
