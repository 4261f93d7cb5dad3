// What a participant is told before an episode, as the paper told its participants: the task,
// which object is theirs and where it should go, in words taken from the scene's truth
// ("The robot will serve you water. Your cup is the red mug; it should go to the right of your
// plate."). Shown by the console and by the writing sheets of the human-written reminder sets;
// never read by a service that decides a correction.
#pragma once

#include <string>

#include "sim/episode.h"

namespace h2r::participant {

// One or two sentences, in the person's frame (their left and right, as sim/scenario.h).
std::string TaskBriefing(const sim::Layout& layout);

}  // namespace h2r::participant
