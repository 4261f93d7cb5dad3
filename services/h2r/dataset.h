// `h2r dataset`: labelled samples made by the project's own simulator, renderer and
// reminder generator. Each sample is the robot-camera frame at the moment a simulated person
// alerts, the reminder they typed, and the labels: the mistake type, the focus cells of the
// object or place where the mistake is, the target cells of the one the correction acts on, and
// the right correction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "interfaces/messages.h"

namespace h2r::front {

struct DatasetOptions {
  int samples = 12000;
  uint64_t seed = 1;
  std::string split = "train";   // "train" or "test": which reminder families are used
  std::string out_dir;
  int samples_per_episode = 4;   // alerts at different reaction times in one episode
  int reminders_per_frame = 1;   // samples per alert frame, each with its own writer and words
  std::vector<Mistake> mistakes; // the mistakes episodes draw from; empty: all four
  std::vector<Scenario> scenarios; // the scenarios episodes draw from; empty: both
  bool any_wrong_object = false; // a wrong region takes any other object of the kind, not
                                 // the nearest (sim::InitialPlan's confusion)
  int threads = 2;               // simulation threads (rendering is one more)
  int width = 320, height = 240; // robot camera
  int frame_size = 128;          // frames are stored resized (box filter) to this square size
  bool progress = true;
};

int RunDataset(const DatasetOptions& options);

}  // namespace h2r::front
