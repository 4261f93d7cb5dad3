// `h2r diff A B`: whether two studies came out the same, apart from the wall clock. Compares
// report.json's episodes (by id: every decision, outcome and detail; numbers within a tolerance;
// the wall-clock latency left out) and every episode's recording (per topic, message by message,
// each decoded with its wall-clock stamps and the serving instances' names cleared; heartbeats,
// which are wall-clock by nature, left out). A lockstep study run twice with the same seed, on
// an idle machine or a loaded one, on one host or three, gives no difference.
#pragma once

#include <ostream>
#include <string>

namespace h2r::front {

struct DiffOptions {
  std::string a, b;          // study folders (report.json, recordings/) or recordings folders
  double tolerance = 1e-9;   // numbers in report.json: |x - y| <= tolerance * max(1, |x|, |y|)
  size_t shown = 10;         // differences printed (all are counted)
};

// 0: the same; 1: they differ (what differs is printed); 2: bad input.
int RunDiff(const DiffOptions& options, std::ostream& out, std::ostream& err);

}  // namespace h2r::front
