// h2r-language-encoder's core: a reminder's words to the question vector of the model.
//
// Reads:  Reminder.
// Writes: ReminderEncoding (tokens, unknown words and their mapping, the question vector,
//         a status that says why a bad reminder cannot be used).
#pragma once

#include <string>

#include "messages.h"
#include "model/model.h"

namespace h2r::encoder {

class EncoderCore final {
 public:
  // `model` may be null: then every encoding says STATUS_NO_MODEL. `served_by` names this
  // service and its version ("h2r-language-encoder@0.1.0+abc").
  EncoderCore(const model::Model* model, std::string served_by)
      : model_(model), served_by_(std::move(served_by)) {}

  ReminderEncoding Encode(const Reminder& reminder) const;

 private:
  const model::Model* model_;
  std::string served_by_;
};

}  // namespace h2r::encoder
