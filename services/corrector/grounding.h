// Grounding the words on what the robot sees: which of several candidates (objects of one kind,
// or places of one kind) a reminder describes, by colour, darkness, size, position relative to
// the person, the robot and the row, and landmarks ("the red one", "the dark one in the front
// row", "the one beside the jug", "on YOUR left", "the red bin"). Computed from the words and the
// camera frame only: each candidate's looks are pooled from the pixels inside its projected box
// (the robot's own perception of where things are, as for the attention), never from the
// scene's truth or the objects' recorded colours.
//
// The cues are read from the reminder's tokens (model::Tokenize's output: lower case, no
// punctuation, contractions expanded) with a small English lexicon of colour, size and position
// words; a cue inside a negation ("not the blue one", "do not take the left one") describes what
// the robot should not do and is not used to choose.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "messages.h"

namespace h2r::corrector {

// The colour classes a pixel falls in (HSV thresholds; the table's brown is none of them).
enum class Hue { kRed, kOrange, kYellow, kGreen, kBlue, kPurple, kWhite, kGrey, kDark, kCount };

// One thing the words may point at: an object or a place, as the robot perceives it.
struct Candidate {
  std::string id;
  std::string category;  // an object's category ("cup", "gear") or a place's kind ("bin")
  Pose pose;
  Vec3 extents;
};

// A camera frame the robot saw (tightly packed RGB8) and the camera it was taken with.
struct View {
  const uint8_t* rgb = nullptr;
  int width = 0, height = 0;
  CameraIntrinsics intrinsics;
  Pose camera_pose;
};

// What the pixels inside a candidate's projected silhouette show.
struct Looks {
  bool visible = false;
  double hue_share[static_cast<int>(Hue::kCount)] = {};  // share of the pixels in each class
  double grey_lightness = 0;  // mean value (0..1) of the achromatic pixels (gears: dark or silver)
  double area_px = 0;         // the silhouette's area in pixels (inside the frame, not the arm)
  double surround = 0;        // upper-quartile value (0..1) of the coloured pixels in its box
  double gain = 1;            // the light the pixels were scaled by (> 1: in a shadow)
};
// The looks of one candidate, its pixels scaled by `gain` (clamped to 1) before they are
// classed.
Looks PoolLooks(const View& view, const Pose& pose, const Vec3& extents, double gain = 1);
// The looks of each candidate, compensated for shadows. For grey things (gears), the coloured
// pixels inside the box are the tray or table they stand on; where that surface is darker
// than under most of the others by more than a quarter, the thing lies in a shadow (the
// arm's, mostly) and its pixels are brightened by the ratio before they are classed, so that a
// silver gear in the arm's shadow does not look like the dark one.
std::vector<Looks> PoolLooksInLight(const View& view, const std::vector<Candidate>& candidates);

// What a reminder says about the thing meant.
struct Description {
  std::vector<Hue> hues;       // colours named ("dark" and "black" are kDark)
  int lightness = 0;           // +1 light, silver, shiny; -1 dark (also in `hues`)
  int size = 0;                // +1 big, -1 small
  bool height = false;         // the size said is the height ("tall", "short")
  bool medium = false;         // neither big nor small: "the medium sized one"
  int lateral = 0;             // +1 right, -1 left, in the person's frame (the robot's flipped)
  bool middle = false;         // "middle", "centre", "between"
  int ordinal = 0;             // with `lateral`: the n-th from that side ("the second from the left")
  int depth = 0;               // +1 near the person (front), -1 near the robot (back, far)
  // Beside the object the robot handles now ("just left of it", "to its right", "in front of
  // that one", "right behind it"): +1 on the person's right / nearer the person, -1 the other way.
  int rel_lateral = 0, rel_depth = 0;
  std::vector<std::string> landmarks;  // categories or kinds next to which it lies; "it": the
                                       // robot's current target
  // An object of the candidates' kind it lies by, named by its colour ("over by the purple
  // cup", "where the red cup is"): the candidate that looks most so.
  std::vector<Hue> landmark_hues;
  bool inside = false;         // a place: a container ("in the bin", "to the red box")
  bool Empty() const {
    return hues.empty() && lightness == 0 && size == 0 && !medium && lateral == 0 && !middle &&
           depth == 0 && rel_lateral == 0 && rel_depth == 0 && landmarks.empty() &&
           landmark_hues.empty() && !inside;
  }
};
// A reminder's description of the object it means and of the place it names: each colour,
// size and position word goes with the nearest noun it modifies ("the dark one", "the red
// bin on my left"); words after "in", "into", "inside" with no noun of their own describe a place.
struct Reading {
  Description object, place;
};
Reading ReadDescription(const std::vector<std::string>& tokens);

// Whether the person says they are not sure ("maybe the one at the back", "i think it is the
// front left one", "i can't really see which"): a guess, which the robot should not act on alone.
bool Hedged(const std::vector<std::string>& tokens);

// One line each, for explanations: the cues a description holds ("dark, left, next to it"),
// and what a candidate's pixels show.
std::string Explain(const Description& description);
std::string Explain(const Looks& looks);

// Where the person sits (the kitchen's seat place, or across the table from the robot, which
// stands at the origin facing +x) and what the scene holds, for positions and landmarks.
struct Surroundings {
  Vec3 person{1.10, 0.0, 0.75};
  std::vector<Candidate> things;  // every object and place (landmarks)
  std::string current_target;     // what "it" and "that one" refer to
};

// One score per candidate (log-scale, 0 for no cue; add to the log of the attention share):
// for each cue, the candidates' feature standardised over the candidates and weighted. All
// zero when the description has no usable cue or there are fewer than two candidates.
std::vector<double> GroundingScores(const Description& words,
                                    const std::vector<Candidate>& candidates,
                                    const std::vector<Looks>& looks,
                                    const Surroundings& around);

}  // namespace h2r::corrector
