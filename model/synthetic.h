// Synthetic alert moments for development and tests: coloured shapes on a table-like
// background and short reminders ("no, the blue cup on the left") whose colour and position
// words name exactly one object. Proves that the network learns to steer attention from words.
#pragma once

#include <cstdint>
#include <vector>

#include "model/dataset.h"

namespace h2r::model {

struct SyntheticOptions {
  int count = 2000;
  uint64_t seed = 1;
  int width = 64, height = 64;     // frame size
  int grid_cols = 8, grid_rows = 8;
  int min_objects = 3, max_objects = 5;
  // Reminder template families reserved for the "test" split (unseen paraphrases); the other
  // samples are "train", except every 10th which is "val".
  bool hold_out_families = true;
};

// Deterministic for a seed. Every sample has a frame (rgb), focus cells, a mistake and a
// correction whose kind and argument follow from the words and whose target is the named object.
std::vector<Sample> GenerateSynthetic(const SyntheticOptions& options);

}  // namespace h2r::model
