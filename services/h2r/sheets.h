// `h2r sheets`: writing sheets for a human-written reminder set. For each episode of a grid
// (scenario x mistake x seed), the observer camera's frames (the person's view) at the moment
// the simulated participant would alert, about a second later and at the end, with the task
// briefing the participant reads and a bystander's sentence of what went wrong; people who
// have never read the reminder generator write reminders from them (model/eval/README.md).
//
// Writes to --out: <sheet>-1.png (the alert), <sheet>-2.png (about a second later) and
// <sheet>-3.png (the end of the uncorrected episode: what happens if nobody speaks, which makes
// a subtle mistake such as a push clear) per episode, sheets.jsonl (one line per episode),
// index.html (every sheet on one page) and README.md (the writer's instructions, how the
// sheets were made).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bus/cli.h"
#include "interfaces/messages.h"

namespace h2r::front {

// Study and dataset episode seeds are all in [1, 1000000007] (a hash modulo 1000000007,
// plus 1: services/h2r/study.cpp PlanStudy, services/h2r/dataset.cpp Simulate, and the
// bag-of-words encoder's fitting layouts), so sheets made from this base up use seeds no
// study and no dataset uses.
inline constexpr uint64_t kSheetSeedBase = 3000000000ull;
inline constexpr uint64_t kLargestStudySeed = 1000000007ull;

struct SheetsOptions {
  int per_cell = 25;                   // sheets per (scenario, mistake)
  int first = 1;                       // the first sheet number drawn; earlier ones are only
                                       // found, so that the numbers and seeds stay the same
  uint64_t seed_base = kSheetSeedBase;
  std::string out_dir;
  std::vector<Scenario> scenarios;     // empty: both
  std::vector<Mistake> mistakes;       // empty: all four
  int width = 640, height = 480;       // the observer camera's frame
  double reaction_s = 0.55;            // the simulated panel's mean reaction time
  double later_s = 1.0;                // the second frame, after the first
  bool progress = true;
};

// One sheet to make: which episode, and its name ("k-wr-003": kitchen, wrong region, the
// third of its cell).
struct SheetPlan {
  std::string sheet;
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  uint64_t seed = 0;
};

// The seed of attempt `index` (0, 1, ...) in cell `cell` (0..7: kitchen then factory, each
// wrong_action, wrong_region, wrong_pose, wrong_spatial_relation): seed_base + 8 * index +
// cell. Growing --per-cell keeps every earlier sheet's seed.
uint64_t SheetSeed(uint64_t seed_base, int cell, uint64_t index);
// The grid's cell number of (scenario, mistake), 0..7; -1 for no mistake.
int SheetCell(Scenario scenario, Mistake mistake);
// "k-wr-003".
std::string SheetName(Scenario scenario, Mistake mistake, int number);
// What a bystander would say went wrong, without naming objects.
std::string WhatWentWrong(Mistake mistake);

// When to take an episode's pictures, from the simulated world alone (100 looks a second, as
// the panel watches the 100 Hz world states).
struct SheetMoments {
  double visible_at_s = -1;  // the mistake first shows (sim::MistakeVisible)
  double alert_at_s = -1;    // visible + reaction: the simulated participant alerts
  double later_at_s = -1;    // alert + later_s, or the last look before the episode ends
  double end_s = -1;         // the uncorrected episode's end
  std::string outcome;       // the uncorrected episode's outcome reason
};
// nullopt when the mistake never shows or the episode ends before the alert.
std::optional<SheetMoments> FindMoments(Scenario scenario, Mistake mistake, uint64_t seed,
                                        double reaction_s, double later_s);

// Adds `h2r sheets` and its options to `app`.
CLI::App* AddSheetsCommand(CLI::App& app, SheetsOptions* options);
int RunSheets(const SheetsOptions& options);

}  // namespace h2r::front
