#include "grounding.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <string_view>

#include "sim/render/camera.h"

namespace h2r::corrector {
namespace {

constexpr int kHues = static_cast<int>(Hue::kCount);

bool In(std::string_view w, std::initializer_list<std::string_view> list) {
  return std::find(list.begin(), list.end(), w) != list.end();
}

// The colour class of one pixel (r, g, b in 0..1), or nullopt for the table's browns and skin.
std::optional<Hue> PixelHue(double r, double g, double b) {
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b});
  const double v = mx, s = mx > 0 ? (mx - mn) / mx : 0;
  if (v < 0.22) return Hue::kDark;
  if (s < 0.20) return v > 0.80 ? Hue::kWhite : (v < 0.40 ? Hue::kDark : Hue::kGrey);
  if (s < 0.35) return std::nullopt;  // washed-out colours: table highlights, skin
  double h = 0;  // degrees
  const double d = mx - mn;
  if (mx == r) {
    h = 60 * std::fmod((g - b) / d, 6.0);
  } else if (mx == g) {
    h = 60 * ((b - r) / d + 2);
  } else {
    h = 60 * ((r - g) / d + 4);
  }
  if (h < 0) h += 360;
  if (h >= 340 || h < 14) return Hue::kRed;
  if (h < 45) {
    // Orange paint is saturated; the wooden table is the same hue, but duller (s about 0.6).
    return (s > 0.80 && v > 0.30) ? std::optional<Hue>(Hue::kOrange) : std::nullopt;
  }
  if (h < 70) return Hue::kYellow;
  if (h < 165) return Hue::kGreen;
  if (h < 255) return Hue::kBlue;
  return Hue::kPurple;
}

std::optional<Hue> HueWord(std::string_view w) {
  if (In(w, {"red", "crimson", "scarlet", "maroon", "pink", "reddish", "cherry"})) return Hue::kRed;
  if (In(w, {"orange", "orangey", "orangish", "amber", "tangerine"})) return Hue::kOrange;
  if (In(w, {"yellow", "yellowish", "gold", "golden", "mustard", "lemon"})) return Hue::kYellow;
  if (In(w, {"green", "greenish", "lime", "olive", "emerald"})) return Hue::kGreen;
  if (In(w, {"blue", "bluish", "navy", "azure", "cobalt", "cyan", "teal"})) return Hue::kBlue;
  if (In(w, {"purple", "violet", "lilac", "lavender", "magenta", "plum", "mauve"})) {
    return Hue::kPurple;
  }
  if (In(w, {"white", "cream", "ivory"})) return Hue::kWhite;
  return std::nullopt;
}

// Nouns a description ends on: the thing meant, or a place.
bool ObjectNoun(std::string_view w) {
  return In(w, {"one", "ones", "cup", "cups", "mug", "mugs", "glass", "tumbler", "beaker",
                "gear", "gears", "cog", "cogs", "sprocket", "wheel", "part", "piece", "thing",
                "item", "object", "disc", "disk", "mine"});
}
bool PlaceNoun(std::string_view w) {
  return In(w, {"bin", "bins", "box", "basket", "bucket", "container", "crate", "tub", "tray",
                "plate", "dish", "side", "pile", "reject", "rejects", "trash", "scrap"});
}
// A landmark noun and the category or place kind it names ("it": the robot's current target).
std::optional<std::string> LandmarkNoun(std::string_view w) {
  if (In(w, {"jug", "pitcher", "carafe", "jar", "kettle"})) return "pitcher";
  if (In(w, {"bottle", "flask"})) return "bottle";
  if (In(w, {"plate", "dish", "saucer"})) return "plate";
  if (In(w, {"tray"})) return "tray";
  if (In(w, {"bin", "box", "basket", "bucket", "container", "crate"})) return "bin";
  if (In(w, {"it", "that", "this", "one", "yours"})) return "it";
  return std::nullopt;
}
bool LandmarkPreposition(const std::vector<std::string>& t, size_t i) {
  const std::string& w = t[i];
  if (In(w, {"beside", "besides", "by", "near", "neighbouring", "neighboring", "alongside",
             "against", "touching"})) {
    return true;
  }
  return In(w, {"next", "close", "closest", "nearest", "closer", "nearer"}) && i + 1 < t.size() &&
         t[i + 1] == "to";
}
// Words that end a clause (the tokeniser drops punctuation): verbs of the task, conjunctions.
bool ClauseBreak(std::string_view w) {
  return In(w, {"and", "then", "but", "so", "or", "put", "place", "drop", "take", "grab", "get",
                "pick", "lift", "move", "bring", "use", "want", "need", "meant", "mean", "go",
                "please", "instead", "rather", "should", "is", "was", "are", "push", "slide",
                "hold", "carry", "set", "toss", "throw", "leave", "stop", "wait", "give"});
}
bool Negator(std::string_view w) {
  return In(w, {"not", "never", "dont", "doesnt", "isnt", "wont", "cant", "aint", "wasnt",
                "except", "wrong", "incorrect"});
}

// A frame word before "left"/"right" within two tokens: +1 the person's, -1 the robot's.
int FrameBefore(const std::vector<std::string>& t, size_t i) {
  for (size_t k = i; k > 0 && k + 2 >= i; --k) {
    const std::string& w = t[k - 1];
    if (In(w, {"your", "robot", "robots", "its", "yours"})) return -1;
    if (In(w, {"my", "me", "mine", "our", "person"})) return +1;
  }
  return +1;  // people speak from where they sit
}

}  // namespace

Looks PoolLooks(const View& view, const Pose& pose, const Vec3& extents) {
  Looks looks;
  if (view.rgb == nullptr || view.width <= 0 || view.height <= 0) return looks;
  const render::Camera cam{view.camera_pose, view.intrinsics};
  const auto hull = render::ProjectedHull(cam, pose, extents);
  if (hull.size() < 3) return looks;
  // The intrinsics are of the frame as published; the pixels may be a different size.
  const double sx = view.intrinsics.width > 0 ? view.width / double(view.intrinsics.width) : 1;
  const double sy = view.intrinsics.height > 0 ? view.height / double(view.intrinsics.height) : 1;
  double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
  for (const auto& p : hull) {
    u0 = std::min(u0, p.x() * sx), u1 = std::max(u1, p.x() * sx);
    v0 = std::min(v0, p.y() * sy), v1 = std::max(v1, p.y() * sy);
  }
  const int i0 = std::max(0, int(std::floor(u0))), i1 = std::min(view.width, int(std::ceil(u1)));
  const int j0 = std::max(0, int(std::floor(v0))), j1 = std::min(view.height, int(std::ceil(v1)));
  int count = 0, grey = 0;
  double grey_sum = 0;
  for (int j = j0; j < j1; ++j) {
    for (int i = i0; i < i1; ++i) {
      if (!render::InsideConvex(hull, {(i + 0.5) / sx, (j + 0.5) / sy})) continue;
      const uint8_t* px = view.rgb + (size_t(j) * view.width + i) * 3;
      const double r = px[0] / 255.0, g = px[1] / 255.0, b = px[2] / 255.0;
      ++count;
      const auto hue = PixelHue(r, g, b);
      if (!hue) continue;
      looks.hue_share[static_cast<int>(*hue)] += 1;
      if (*hue == Hue::kGrey || *hue == Hue::kDark || *hue == Hue::kWhite) {
        grey_sum += std::max({r, g, b});
        ++grey;
      }
    }
  }
  if (count == 0) return looks;
  looks.visible = true;
  for (double& share : looks.hue_share) share /= count;
  looks.grey_lightness = grey > 0 ? grey_sum / grey : 0;
  looks.area_px = count;
  return looks;
}

Reading ReadDescription(const std::vector<std::string>& t) {
  Reading out;
  // Modifiers wait for the noun they go with; a position phrase after a noun goes with it.
  Description pending;
  Description* last_noun = nullptr;  // the group of the last noun in this clause
  bool into = false;                 // after "in"/"into": a bare description is a place
  auto flush = [&](Description* group) {
    Description& g = *group;
    // A later colour of the destination wins over an earlier one ("... it goes in the red bin");
    // an object's colours add up (a later one may be another cup it is pushed towards).
    if (group == &out.place && !pending.hues.empty()) {
      g.hues = pending.hues;
    } else {
      g.hues.insert(g.hues.end(), pending.hues.begin(), pending.hues.end());
    }
    if (pending.lightness) g.lightness = pending.lightness;
    if (pending.size) g.size = pending.size;
    if (pending.lateral) g.lateral = pending.lateral;
    if (pending.middle) g.middle = true;
    if (pending.ordinal) g.ordinal = pending.ordinal;
    if (pending.depth) g.depth = pending.depth;
    g.landmarks.insert(g.landmarks.end(), pending.landmarks.begin(), pending.landmarks.end());
    pending = Description{};
  };
  auto default_group = [&]() { return into ? &out.place : &out.object; };
  // Which tokens a negation covers: from a negator to the end of the noun phrase after it
  // (at most six words), and the phrase before "is wrong" ("the blue one is wrong").
  std::vector<bool> negated_at(t.size(), false);
  for (size_t i = 0; i < t.size(); ++i) {
    if (!Negator(t[i])) continue;
    negated_at[i] = true;
    // A negated verb ("do not take the blue one") takes its object into the scope.
    for (size_t k = i + 1; k < t.size() && k < i + 7 && t[k] != "it" &&
                           (!ClauseBreak(t[k]) || (k == i + 1 && t[k] != "but"));
         ++k) {
      negated_at[k] = true;
      if (ObjectNoun(t[k]) || PlaceNoun(t[k])) {
        // A negated verb's destination is negated with it: "don't drop it in the green bin".
        const bool verb = i + 1 < t.size() && ClauseBreak(t[i + 1]) && t[i + 1] != "but";
        if (!verb || PlaceNoun(t[k]) || k + 1 >= t.size() ||
            !In(t[k + 1], {"in", "into", "inside", "on", "onto", "to"})) {
          break;
        }
        size_t end = k + 2;
        while (end < t.size() && end < k + 7 && !ClauseBreak(t[end]) && !PlaceNoun(t[end])) ++end;
        if (end < t.size() && PlaceNoun(t[end])) {
          for (size_t m = k + 1; m <= end; ++m) negated_at[m] = true;
        }
        break;
      }
    }
    if ((t[i] == "wrong" || t[i] == "incorrect") && i > 0 &&
        In(t[i - 1], {"is", "was", "are", "looks"})) {
      for (size_t k = i - 1; k > 0 && k + 6 > i; --k) {
        if (ClauseBreak(t[k - 1]) && !In(t[k - 1], {"is", "was", "are"})) break;
        negated_at[k - 1] = true;
      }
    }
  }
  for (size_t i = 0; i < t.size(); ++i) {
    const std::string& w = t[i];
    const bool negated = negated_at[i];
    if (Negator(w)) continue;
    if (ClauseBreak(w)) {
      if (!pending.Empty()) flush(last_noun ? last_noun : default_group());
      last_noun = nullptr;
      into = false;
      continue;
    }
    if (In(w, {"in", "into", "inside", "onto"})) into = true;
    if (LandmarkPreposition(t, i)) {
      // "next to the jug", "closest to me", "beside it": the following noun is a landmark.
      size_t k = i + 1;
      if (k < t.size() && t[k] == "to") ++k;
      for (; k < t.size() && k < i + 6; ++k) {
        if (In(t[k], {"me", "person", "us"})) {
          if (!negated) pending.depth = +1;
          break;
        }
        if (In(t[k], {"you", "robot", "arm"})) {
          if (!negated) pending.depth = -1;
          break;
        }
        const auto lm = LandmarkNoun(t[k]);
        if (lm) {
          if (!negated) pending.landmarks.push_back(*lm);
          break;
        }
        if (ClauseBreak(t[k])) break;
      }
      if (k < t.size() && k < i + 6 && !ClauseBreak(t[k])) i = k;
      continue;
    }
    if (ObjectNoun(w) || PlaceNoun(w)) {
      Description* group = ObjectNoun(w) ? &out.object : &out.place;
      if (w == "side") group = &out.place;  // "on the left side (of the plate)"
      if (!negated) {
        flush(group);
        // One goes into a container, not beside it.
        if (In(w, {"bin", "bins", "box", "basket", "bucket", "container", "crate", "tub"})) {
          out.place.inside = true;
        }
      }
      pending = Description{};
      last_noun = group;
      continue;
    }
    if (negated) continue;
    // A colour, with "dark"/"light" before it as its shade only.
    if (const auto hue = HueWord(w)) {
      pending.hues.push_back(*hue);
      if (pending.lightness && i > 0 && In(t[i - 1], {"dark", "light", "pale", "bright"})) {
        pending.lightness = 0;
      }
    } else if (In(w, {"dark", "darker", "darkest", "black", "blackish", "grey", "gray", "greyish",
                      "grayish", "dull", "dirty", "darkened", "charcoal"})) {
      pending.lightness = -1;
    } else if (In(w, {"silver", "silvery", "shiny", "light", "lighter", "bright", "brighter",
                      "pale", "metallic", "clean"})) {
      pending.lightness = +1;
    } else if (In(w, {"big", "bigger", "biggest", "large", "larger", "largest", "huge", "tall",
                      "taller", "tallest", "giant", "wide", "fat"})) {
      pending.size = +1;
    } else if (In(w, {"small", "smaller", "smallest", "little", "tiny", "short", "shorter",
                      "mini", "narrow", "thin"})) {
      pending.size = -1;
    } else if (In(w, {"left", "leftmost", "lefthand"})) {
      pending.lateral = FrameBefore(t, i) > 0 ? -1 : +1;
    } else if (In(w, {"rightmost", "righthand"}) ||
               (w == "right" && i > 0 &&
                In(t[i - 1], {"my", "your", "on", "to", "far", "its", "robots", "robot", "at",
                              "the"}) &&
                !(t[i - 1] == "the" && i + 1 < t.size() && In(t[i + 1], {"one", "cup", "gear"})))) {
      pending.lateral = FrameBefore(t, i) > 0 ? +1 : -1;
    } else if (In(w, {"middle", "center", "centre", "central", "between"})) {
      pending.middle = true;
    } else if (In(w, {"first", "1st", "second", "2nd", "third", "3rd", "fourth", "4th"})) {
      pending.ordinal = In(w, {"first", "1st"})    ? 1
                        : In(w, {"second", "2nd"}) ? 2
                        : In(w, {"third", "3rd"})  ? 3
                                                   : 4;
    } else if (In(w, {"front", "nearest", "closest", "nearer", "closer", "back", "rear", "far",
                      "farthest", "furthest", "farther", "further", "behind"})) {
      // Near (front) is the person's side, far (back) the robot's; "from you" or "you" right
      // after ("furthest from you", "nearest you") turns it round.
      int depth = In(w, {"front", "nearest", "closest", "nearer", "closer"}) ? +1 : -1;
      for (size_t k = i + 1; k < t.size() && k <= i + 3; ++k) {
        if (In(t[k], {"you", "robot", "arm"})) depth = -depth;
        if (In(t[k], {"you", "robot", "arm", "me"}) || ClauseBreak(t[k])) break;
      }
      pending.depth = depth;
    } else {
      continue;
    }
    // A position word right after a noun ("the red bin on my left") belongs to that noun.
    if (last_noun && (pending.lateral || pending.middle || pending.depth) &&
        pending.hues.empty() && pending.size == 0 && pending.lightness == 0) {
      flush(last_noun);
    }
  }
  if (!pending.Empty()) flush(last_noun ? last_noun : default_group());
  return out;
}

std::vector<double> GroundingScores(const Description& words,
                                    const std::vector<Candidate>& candidates,
                                    const std::vector<Looks>& looks,
                                    const Surroundings& around) {
  const size_t n = candidates.size();
  std::vector<double> score(n, 0.0);
  if (n < 2 || looks.size() != n || words.Empty()) return score;
  // Adds weight * the feature standardised over the candidates (floor: below it, no cue).
  auto add = [&](const std::vector<double>& f, double floor, double weight) {
    double mean = 0, var = 0;
    for (double x : f) mean += x;
    mean /= n;
    for (double x : f) var += (x - mean) * (x - mean);
    const double sd = std::max(std::sqrt(var / n), floor);
    for (size_t i = 0; i < n; ++i) score[i] += weight * std::clamp((f[i] - mean) / sd, -2.5, 2.5);
  };
  bool all_visible = true;
  for (const Looks& l : looks) all_visible = all_visible && l.visible;
  std::vector<double> f(n);
  if (all_visible) {
    if (!words.hues.empty()) {
      for (size_t i = 0; i < n; ++i) {
        f[i] = 0;
        for (Hue h : words.hues) {
          f[i] += looks[i].hue_share[static_cast<int>(h)];
          // A white thing's shaded sides render grey.
          if (h == Hue::kWhite) f[i] += looks[i].hue_share[static_cast<int>(Hue::kGrey)];
        }
      }
      add(f, 0.03, 3.0);
    }
    if (words.lightness != 0) {
      for (size_t i = 0; i < n; ++i) f[i] = words.lightness * looks[i].grey_lightness;
      add(f, 0.04, 3.0);
    }
  }
  if (words.size != 0) {
    // The perceived box's size, not the pixels' area: a far cup looks smaller to the camera.
    double mean = 0;
    for (size_t i = 0; i < n; ++i) {
      const Vec3& e = candidates[i].extents;
      f[i] = std::cbrt(std::max(0.0, e.x * e.y * e.z));
      mean += f[i] / n;
    }
    for (size_t i = 0; i < n; ++i) f[i] *= words.size;
    add(f, 0.10 * mean, 1.5);
  }
  // Positions in the person's frame: the person faces the robot (-x), so their right is +y.
  if (words.lateral != 0 && words.ordinal > 0) {
    // The n-th of the row of everything of the kind, counted from the side named.
    std::vector<double> row;
    for (const Candidate& c : around.things) {
      if (c.category == candidates[0].category) row.push_back(words.lateral * c.pose.position.y);
    }
    std::sort(row.begin(), row.end(), std::greater<double>());
    if (static_cast<size_t>(words.ordinal) <= row.size()) {
      const double nth = row[words.ordinal - 1];
      for (size_t i = 0; i < n; ++i) {
        f[i] = -std::abs(words.lateral * candidates[i].pose.position.y - nth);
      }
      add(f, 0.03, 3.0);
    }
  } else if (words.lateral != 0) {
    for (size_t i = 0; i < n; ++i) f[i] = words.lateral * candidates[i].pose.position.y;
    add(f, 0.03, 2.0);
  }
  if (words.middle) {
    // The middle of the row of everything of the kind (the current target included).
    double lo = 1e9, hi = -1e9;
    for (const Candidate& c : around.things) {
      if (c.category != candidates[0].category) continue;
      lo = std::min(lo, c.pose.position.y), hi = std::max(hi, c.pose.position.y);
    }
    if (lo > hi) lo = hi = 0;
    const double centre = (lo + hi) / 2;
    for (size_t i = 0; i < n; ++i) f[i] = -std::abs(candidates[i].pose.position.y - centre);
    add(f, 0.03, 2.0);
  }
  if (words.depth != 0) {
    // Along the table, towards the person's side (front, "closest to me") or the robot's:
    // the rows people see, not the straight-line distance, which the row's spread dominates.
    const double towards = around.person.x >= 0 ? 1.0 : -1.0;
    for (size_t i = 0; i < n; ++i) f[i] = words.depth * towards * candidates[i].pose.position.x;
    add(f, 0.03, 1.5);
  }
  for (const std::string& landmark : words.landmarks) {
    std::vector<const Candidate*> marks;
    for (const Candidate& c : around.things) {
      if (landmark == "it" ? c.id == around.current_target : c.category == landmark) {
        marks.push_back(&c);
      }
    }
    if (marks.empty()) continue;
    for (size_t i = 0; i < n; ++i) {
      double d = 1e9;
      for (const Candidate* m : marks) {
        if (m->id == candidates[i].id) continue;
        d = std::min(d, std::hypot(candidates[i].pose.position.x - m->pose.position.x,
                                   candidates[i].pose.position.y - m->pose.position.y));
      }
      f[i] = d < 1e9 ? -d : -1.0;  // the landmark itself is not next to itself
    }
    add(f, 0.03, 2.0);
  }
  return score;
}

}  // namespace h2r::corrector
