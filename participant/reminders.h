// The simulated participant's words: a natural-language reminder typed while watching the robot
// make a mistake, as crowd workers type them ("no no, the other cup - the blue one on your left",
// "careful, you're holding the gear by its teeth").
//
// Pure functions of (layout, mistake, robot plan, writing style, split, rng state). No DDS, no
// clock, no globals. Used by the simulated panel (simulated_panel.h) to publish Reminder messages and by the
// dataset tool (issue 8) to label training and held-out samples.
//
// Conventions (the same ones the simulator's Relation and the oracle use):
//  - World frame: z up, the robot base at the origin of the table top, the robot faces +x, the
//    person stands across the table on +x facing -x.
//  - A Relation is stated as the person sees it (sim::PlacementGoal does the same): kRightOf is
//    +y of the reference place (the person's right, the robot's left), kLeftOf is -y,
//    kInFrontOf is +x (towards the person), kBehind is -x (towards the robot).
//  - "your left" (speaking to the robot) is +y; "my left" (the person's own) is -y. "close to
//    you" is small x, "close to me" is large x.
//
// Paraphrase families: every sentence frame ("k_region_mine": "that's not my cup, mine is ...")
// and every referring-expression phrasing ("ref_colour_pre": "the blue cup"; its held-out twin
// "ref_colour_rel": "the cup that's blue") belongs to a named family, and each family belongs to
// exactly one Split. Split::kTest draws only from families that Split::kTrain never uses; both
// splits cover every scenario x mistake and every attribute kind (colour, shape, size, position,
// ordinal, landmark, kind). Words inside the phrases (cue words, synonyms, fillers, typos) are
// shared, so a model trained on kTrain has seen the vocabulary of kTest but not its sentences.
// Frame names start with k_ (kitchen), f_ (factory) or x_ (both).
//
// Scene words come from the layout: ObjectInfo.category ("cup", "gear", ...), color, shape
// ("mug", "tumbler", "chipped gear", ...), size; PlaceInfo.kind ("plate", "bin", ...), and for
// bins the id ("reject_bin", "good_bin") when the kind alone does not tell them apart.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "messages.h"
#include "sim/episode.h"

namespace h2r::participant {

enum class Split { kTrain, kTest };

// Whose left the participant means: the robot's ("your left") or their own ("my left").
enum class Viewpoint { kRobot, kPerson };

// What the participant sees when they type: the scene, the mistake and what the robot is doing.
// `layout` must outlive the context.
struct ReminderContext {
  const sim::Layout& layout;
  Mistake mistake = Mistake::kNone;
  RobotPlan plan;  // the robot's current (mistaken) plan
};

// How one participant writes. Probabilities are per reminder unless stated otherwise.
struct WritingStyle {
  double politeness = 0.3;    // "please", "could you ..."
  double urgency = 0.4;       // "stop!", "wait", "STOP"
  double verbosity = 0.5;     // probability of each optional phrase
  double hedging = 0.1;       // "I think", "maybe"
  double filler_rate = 0.1;   // per clause: "um", "uh", "no no"
  double typo_rate = 0.02;    // per word (words of 2+ letters): adjacent key, drop, double, swap
  double reorder_rate = 0.3;  // swap movable clauses, postpose attributes
  double hard_rate = 0.05;    // deliberately hard but fair: rare synonym, misspelled colour
  double lowercase = 0.5;     // types everything in lower case
  double terse = 0.2;         // drops articles and "it's", telegraphic style
  // Preference weights for the kind of referring expression (unnormalised, >= 0).
  double prefer_colour = 1.0;
  double prefer_shape = 1.0;
  double prefer_size = 0.5;
  double prefer_position = 1.0;
  double prefer_ordinal = 0.5;
  double prefer_landmark = 0.5;
  Viewpoint viewpoint = Viewpoint::kRobot;
  double viewpoint_switch = 0.1;  // chance one reminder uses the other viewpoint

  // A participant drawn from `seed`: same seed, same style.
  static WritingStyle FromSeed(uint64_t seed);
};

// The kinds of attribute a referring expression can use.
enum class AttributeKind { kColour, kShape, kSize, kPosition, kOrdinal, kLandmark, kKind };
inline constexpr int kNumAttributeKinds = 7;
std::string_view Name(AttributeKind kind);  // "colour", "shape", ...

struct GeneratedReminder {
  std::string text;        // what the participant typed
  std::string family;      // the sentence-frame family ("k_region_contrast", ...)
  std::string ref_family;  // the referring-expression family, "" when nothing is described
  std::vector<AttributeKind> attributes;  // attribute kinds the description uses
  std::string clean_text;  // the same reminder before typos and deliberate misspellings
  // The words that single out the object or place the reminder is about, or the relation to
  // the place (the first said, before casing and terse article dropping); "" when none was said.
  // Other objects or places the reminder names (the one the robot took, where the object goes
  // or is going) are not in it.
  std::string reference;
  // Id of the object or place the reminder is about: the object handled (wrong action, pose),
  // the meant object (wrong region), the place it should go (wrong spatial relation; note that
  // sim::FocusOf names the wrong bin there, where the mistake shows).
  std::string focus;
  int words = 0;           // words in clean_text
  int typos = 0;           // words altered by random typos
  bool hard = false;       // contains a deliberately hard wording
  std::string error;       // non-empty when no reminder could be made (then text is empty)
};

// One reminder for the mistake in `context`, drawing all randomness from `rng`. The reminder
// carries what is needed to fix the mistake: what to do (wrong_action), how to hold it
// (wrong_pose), which object is meant, described so that it is unique in the layout
// (wrong_region), and where it should go (wrong_spatial_relation). Spatial words are true for the
// layout from the viewpoint they name. On bad input (Mistake::kNone, a target id missing from the
// layout, an object that no attribute can single out) the result has `error` set, naming the
// field.
GeneratedReminder GenerateReminder(const ReminderContext& context, const WritingStyle& style,
                                   Split split, std::mt19937_64& rng);

// Every family name (sentence frames and referring expressions) used by `split`.
std::vector<std::string> Families(Split split);
// The split a family belongs to; kTrain for an unknown name, with *known = false.
Split SplitOfFamily(std::string_view name, bool* known = nullptr);

// Family metadata, for coverage checks and dataset reports.
struct FamilyInfo {
  std::string name;
  Split split = Split::kTrain;
  bool kitchen = false, factory = false;  // scenarios it applies to
  Mistake mistake = Mistake::kNone;       // kNone for a referring-expression family
  AttributeKind attribute = AttributeKind::kColour;  // for a referring-expression family
  bool is_reference = false;
};
std::vector<FamilyInfo> AllFamilies();

}  // namespace h2r::participant
