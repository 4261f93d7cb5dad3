#include "grounding.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <string_view>

#include "sim/render/camera.h"

namespace h2r::corrector {
namespace {

constexpr int kHues = static_cast<int>(Hue::kCount);
constexpr const char* kHueNames[kHues] = {"red",    "orange", "yellow", "green", "blue",
                                          "purple", "white",  "grey",   "dark"};

// A box's size as one length: the cube root of its volume.
double BoxSize(const Vec3& e) { return std::cbrt(std::max(0.0, e.x * e.y * e.z)); }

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
             "against", "touching", "toward", "towards", "past"})) {
    return true;
  }
  if (w == "where" && i + 1 < t.size() && In(t[i + 1], {"the", "a"})) return true;
  return In(w, {"next", "close", "closest", "nearest", "closer", "nearer"}) && i + 1 < t.size() &&
         t[i + 1] == "to";
}
// Words that end a clause (the tokeniser drops punctuation): verbs of the task, conjunctions.
bool ClauseBreak(std::string_view w) {
  return In(w, {"and", "then", "but", "so", "or", "put", "place", "drop", "take", "grab", "get",
                "pick", "lift", "move", "bring", "use", "want", "need", "meant", "mean", "go",
                "please", "instead", "rather", "should", "is", "was", "are", "push", "slide",
                "hold", "carry", "set", "toss", "throw", "leave", "stop", "wait", "give",
                "goes", "going", "belongs"});
}
bool Negator(std::string_view w) {
  return In(w, {"not", "never", "dont", "doesnt", "isnt", "wont", "cant", "aint", "wasnt",
                "except", "wrong", "incorrect", "leave"});
}

// Whether t[i..] reads "of it", "of that (one)", "of this (one)": a side of the object the robot
// handles now.
bool OfIt(const std::vector<std::string>& t, size_t i) {
  return i + 1 < t.size() && t[i] == "of" && In(t[i + 1], {"it", "that", "this", "yours"});
}
// Whether t[i..] points at the object the robot handles: "it", "that (one)", "this (one)", or
// "the one you are holding|grabbing|taking|have".
bool ThatOne(const std::vector<std::string>& t, size_t i) {
  if (i >= t.size()) return false;
  if (In(t[i], {"it", "that", "this", "yours"})) return true;
  return i + 2 < t.size() && t[i] == "the" && t[i + 1] == "one" && t[i + 2] == "you";
}
// Words of a position phrase ("in the back right corner of the tray"), which a negation of the
// noun before them covers too.
bool PositionPhraseWord(std::string_view w) {
  return In(w, {"in", "at", "on", "of", "the", "a", "middle", "center", "centre", "back", "front",
                "rear", "left", "right", "row", "corner", "far", "top", "bottom", "end", "side",
                "tray", "table", "edge", "near", "nearest", "closest", "to", "my", "your", "me",
                "you", "over", "from", "furthest", "farthest", "hand"});
}
// Position words after "in" ("in the middle", "in front"): not a container.
bool PositionAfterIn(std::string_view w) {
  return In(w, {"middle", "center", "centre", "front", "back", "rear", "corner", "row", "left",
                "right", "top", "bottom", "between"});
}

// "your", and how it is often typed ("ur", "yoru", "yuor").
bool YourWord(std::string_view w) { return In(w, {"your", "ur", "yoru", "yuor", "yor"}); }

// A frame word before "left"/"right" within two tokens: +1 the person's, -1 the robot's.
int FrameBefore(const std::vector<std::string>& t, size_t i) {
  for (size_t k = i; k > 0 && k + 2 >= i; --k) {
    const std::string& w = t[k - 1];
    if (YourWord(w) || In(w, {"robot", "robots", "yours"})) return -1;
    if (In(w, {"my", "me", "mine", "our", "person"})) return +1;
  }
  return +1;  // people speak from where they sit
}

}  // namespace

Looks PoolLooks(const View& view, const Pose& pose, const Vec3& extents, double gain) {
  Looks looks;
  looks.gain = gain;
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
  std::vector<double> around;  // the coloured surface (tray, table) seen between its edges
  for (int j = j0; j < j1; ++j) {
    for (int i = i0; i < i1; ++i) {
      if (!render::InsideConvex(hull, {(i + 0.5) / sx, (j + 0.5) / sy})) continue;
      const uint8_t* px = view.rgb + (size_t(j) * view.width + i) * 3;
      const int mx = std::max({px[0], px[1], px[2]}), mn = std::min({px[0], px[1], px[2]});
      if (mx >= 20 && mx - mn >= 0.25 * mx) around.push_back(mx / 255.0);
      // Near-black grey pixels are the robot's own arm in front of the thing (nothing on the
      // table is black): not the thing's looks.
      if (mx < 0.17 * 255 && mx - mn < 0.35 * mx) continue;
      const double r = std::min(1.0, gain * px[0] / 255.0);
      const double g = std::min(1.0, gain * px[1] / 255.0);
      const double b = std::min(1.0, gain * px[2] / 255.0);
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
  if (around.size() >= 8) {
    // The upper quartile: the lit surface, not the thing's own shadow cast beside it.
    const auto q = around.begin() + around.size() * 3 / 4;
    std::nth_element(around.begin(), q, around.end());
    looks.surround = *q;
  }
  if (count == 0) return looks;
  looks.visible = true;
  for (double& share : looks.hue_share) share /= count;
  looks.grey_lightness = grey > 0 ? grey_sum / grey : 0;
  looks.area_px = count;
  return looks;
}

std::vector<Looks> PoolLooksInLight(const View& view, const std::vector<Candidate>& candidates) {
  std::vector<Looks> looks;
  for (const Candidate& c : candidates) looks.push_back(PoolLooks(view, c.pose, c.extents));
  // Only grey things (gears, a white cup): the coloured pixels inside their box are then the
  // surface they stand on, seen between their teeth and at the box's corners.
  auto grey = [](const Looks& l) {
    const auto share = [&](Hue h) { return l.hue_share[static_cast<int>(h)]; };
    return l.visible && l.surround > 0 &&
           share(Hue::kWhite) + share(Hue::kGrey) + share(Hue::kDark) >= 0.5;
  };
  std::vector<double> lit;
  for (const Looks& l : looks) {
    if (grey(l)) lit.push_back(l.surround);
  }
  if (lit.size() < 3) return looks;
  // The light on most of them is the scene's: the median of their surroundings.
  std::sort(lit.begin(), lit.end());
  const double reference = lit[lit.size() / 2];
  for (size_t i = 0; i < looks.size(); ++i) {
    if (!grey(looks[i]) || looks[i].surround >= 0.75 * reference) continue;
    const double gain = std::min(4.0, reference / std::max(looks[i].surround, 0.02));
    looks[i] = PoolLooks(view, candidates[i].pose, candidates[i].extents, gain);
  }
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
    if (pending.size) g.size = pending.size, g.height = pending.height, g.medium = false;
    if (pending.medium) g.medium = true, g.size = 0;
    if (pending.lateral) g.lateral = pending.lateral;
    if (pending.middle) g.middle = true;
    if (pending.ordinal) g.ordinal = pending.ordinal;
    if (pending.depth) g.depth = pending.depth;
    if (pending.rel_lateral) g.rel_lateral = pending.rel_lateral;
    if (pending.rel_depth) g.rel_depth = pending.rel_depth;
    g.landmarks.insert(g.landmarks.end(), pending.landmarks.begin(), pending.landmarks.end());
    g.landmark_hues.insert(g.landmark_hues.end(), pending.landmark_hues.begin(),
                           pending.landmark_hues.end());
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
        size_t m = k + 1;  // the first word after what is negated
        // A negated verb's destination is negated with it: "don't drop the gear in the green
        // bin", "do not put the one to my left to the left of the plate".
        const bool verb = i + 1 < t.size() && ClauseBreak(t[i + 1]) && t[i + 1] != "but";
        if (verb && ObjectNoun(t[k]) && m < t.size() &&
            In(t[m], {"in", "into", "inside", "on", "onto", "to"})) {
          size_t end = k + 2;
          while (end < t.size() && end < k + 10 && !ClauseBreak(t[end]) && !PlaceNoun(t[end])) {
            ++end;
          }
          if (end < t.size() && PlaceNoun(t[end])) {
            for (; m <= end; ++m) negated_at[m] = true;
          }
        }
        if (PlaceNoun(t[m - 1])) {
          // A negated relation, with what it is to and its frame: "not on the left side of the
          // plate, my left", "not to the right of the dish your right".
          for (; m < t.size() && (PositionPhraseWord(t[m]) || PlaceNoun(t[m])); ++m) {
            negated_at[m] = true;
          }
        } else if (m < t.size() && In(t[m], {"in", "at", "on", "of", "to", "over", "furthest",
                                             "farthest", "closest", "nearest"})) {
          // Where the negated object lies: "not the gear in the back right corner of the tray",
          // "do not take the small part to your right" (a phrase naming a destination aside).
          size_t end = m;
          bool destination = false;
          while (end < t.size() && PositionPhraseWord(t[end])) {
            destination |= PlaceNoun(t[end]) && !In(t[end], {"tray", "side"});
            ++end;
          }
          for (; m < end && !destination; ++m) negated_at[m] = true;
        }
        break;
      }
    }
  }
  // What "is wrong", "is not ..." or "is fine" is said of: "the blue one is wrong", "the gear at
  // the front right of the tray is not the chipped one", "the small cog to your left is fine".
  for (size_t i = 1; i < t.size(); ++i) {
    if (!In(t[i], {"wrong", "incorrect", "not", "fine", "ok", "okay", "good"}) ||
        !In(t[i - 1], {"is", "was", "are", "looks"})) {
      continue;
    }
    for (size_t k = i - 1; k > 0 && k + 10 > i; --k) {
      if (ClauseBreak(t[k - 1]) && !In(t[k - 1], {"is", "was", "are"})) break;
      negated_at[k - 1] = true;
    }
  }
  // What the robot is doing, said as such ("you are heading for the left side", "ur taking it
  // to the left", "... instead of dropping it in the green one"): the sides, colours and places
  // in it are where it should not go, not where it should.
  auto doing_ing = [&](size_t k) {
    return k < t.size() && t[k].size() > 4 && t[k].ends_with("ing") &&
           !In(t[k], {"thing", "something", "nothing", "anything", "everything"});
  };
  for (size_t i = 0; i + 1 < t.size(); ++i) {
    size_t from = 0;
    if (t[i] == "you" && In(t[i + 1], {"are", "were"})) {
      size_t k = i + 2;
      if (k < t.size() && In(t[k], {"now", "still", "just", "clearly"})) ++k;
      if (doing_ing(k)) from = k + 1;
    } else if (In(t[i], {"ur", "youre", "yer"}) && doing_ing(i + 1)) {
      from = i + 2;
    } else if ((t[i] == "instead" && t[i + 1] == "of") || (t[i] == "rather" && t[i + 1] == "than")) {
      from = i + 2;
    }
    if (from == 0) continue;
    for (size_t k = from; k < t.size() && k < from + 10; ++k) {
      if (k > from && ClauseBreak(t[k])) break;
      if (In(t[k], {"i", "it", "its"}) && k > from + 1) break;
      if (PositionPhraseWord(t[k]) || PlaceNoun(t[k]) || HueWord(t[k]) ||
          In(t[k], {"leftmost", "rightmost", "behind", "side", "one", "ones"})) {
        negated_at[k] = true;
      }
    }
  }
  // "that is a white gear", "it is a good one": what the robot handles now, not the one meant
  // (unlike "it is the dark one").
  for (size_t i = 0; i + 2 < t.size(); ++i) {
    if (!In(t[i], {"that", "this", "it"}) || (i > 0 && !ClauseBreak(t[i - 1]) &&
                                              !In(t[i - 1], {"no", "nope", "nah", "wait", "oh"}))) {
      continue;
    }
    size_t k = i + 1;
    if (t[k] == "one") ++k;
    if (k + 1 >= t.size() || t[k] != "is" || !In(t[k + 1], {"a", "an", "just", "only"})) continue;
    for (size_t m = k + 1; m < t.size() && m < k + 7; ++m) {
      negated_at[m] = true;
      if (ObjectNoun(t[m])) break;
    }
  }
  for (size_t i = 0; i < t.size(); ++i) {
    const std::string& w = t[i];
    const bool negated = negated_at[i];
    if (Negator(w)) continue;
    if (ClauseBreak(w)) {
      if (!pending.Empty()) flush(last_noun ? last_noun : default_group());
      last_noun = nullptr;
      // After "goes", "put", "set": a bare description is of where it goes ("please" and
      // "instead" do not change that).
      if (!In(w, {"please", "instead", "rather"})) {
        into = In(w, {"go", "goes", "going", "belongs", "put", "place", "set", "drop", "bring",
                      "move", "take", "carry"}) ||
               // "i want it on the left", "i need them to the right of the plate"
               (In(w, {"want", "need"}) && i + 1 < t.size() && In(t[i + 1], {"it", "them"}));
      }
      continue;
    }
    if (In(w, {"in", "into", "inside", "onto"})) {
      // "in the middle", "in front": a position, not a container.
      size_t k = i + 1;
      while (k < t.size() && In(t[k], {"the", "a"})) ++k;
      if (w != "in" || k >= t.size() || !PositionAfterIn(t[k])) into = true;
    }
    // The tray and the table hold what is described: "the back left of the tray" is the gear's
    // place, not a destination.
    if (In(w, {"tray", "table", "tabletop"})) {
      into = false;
      continue;
    }
    if (LandmarkPreposition(t, i)) {
      // "next to the jug", "closest to me", "beside it": the following noun is a landmark.
      size_t k = i + 1;
      if (k < t.size() && t[k] == "to") ++k;
      std::vector<Hue> hues;  // of a landmark of the objects' own kind
      for (; k < t.size() && k < i + 6; ++k) {
        if (const auto hue = HueWord(t[k])) hues.push_back(*hue);
        if (ObjectNoun(t[k]) && !In(t[k], {"one", "ones", "mine"}) && !hues.empty()) {
          if (!negated) {
            pending.landmark_hues.insert(pending.landmark_hues.end(), hues.begin(), hues.end());
          }
          break;
        }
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
      // "the dark reject goes in the red one": a reject that goes somewhere is the gear.
      if (In(w, {"reject", "rejects"}) && i + 1 < t.size() &&
          In(t[i + 1], {"goes", "go", "belongs", "belong", "needs", "should", "has", "must"})) {
        group = &out.object;
      }
      // "it goes in the one on your left", "in the red one": a container.
      if (In(w, {"one", "ones"})) {
        size_t k = i;
        while (k > 0 && k + 3 > i && (HueWord(t[k - 1]) || In(t[k - 1], {"big", "small", "other"}))) {
          --k;
        }
        if (k >= 2 && In(t[k - 1], {"the", "that"}) && In(t[k - 2], {"in", "into", "inside"})) {
          group = &out.place;
        }
      }
      // "the reject bin is the red one": the one is a place.
      if (In(w, {"one", "ones"})) {
        for (size_t k = i; k > 1 && k + 4 > i; --k) {
          if (In(t[k - 1], {"is", "was"})) {
            if (PlaceNoun(t[k - 2]) && t[k - 2] != "side") group = &out.place;
            break;
          }
        }
      }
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
      pending.height = In(w, {"tall", "taller", "tallest"});
    } else if (In(w, {"small", "smaller", "smallest", "little", "tiny", "short", "shorter",
                      "shortest", "mini", "narrow", "thin"})) {
      pending.size = -1;
      pending.height = In(w, {"short", "shorter", "shortest"});
    } else if (In(w, {"left", "right"}) && i > 0 && t[i - 1] == "its" && i + 1 < t.size() &&
               In(t[i + 1], {"side", "edge", "half", "part"})) {
      continue;  // a part of the object ("a bald spot on its right side"), not where it lies
    } else if (In(w, {"left", "right"}) &&
               ((i > 0 && t[i - 1] == "its") || OfIt(t, i + 1))) {
      // Beside the object the robot handles: "just left of it", "to its right".
      pending.rel_lateral = w == "right" ? +1 : -1;
      if (OfIt(t, i + 1)) i += 2;
    } else if (In(w, {"left", "leftmost", "lefthand"})) {
      pending.lateral = FrameBefore(t, i) > 0 ? -1 : +1;
    } else if (In(w, {"rightmost", "righthand"}) ||
               (w == "right" && i > 0 &&
                (In(t[i - 1], {"my", "on", "to", "far", "robots", "robot", "at", "the", "front",
                               "back", "rear", "top", "bottom"}) ||
                 YourWord(t[i - 1])) &&
                !(t[i - 1] == "the" && i + 1 < t.size() && In(t[i + 1], {"one", "cup", "gear"})))) {
      pending.lateral = FrameBefore(t, i) > 0 ? +1 : -1;
    } else if (In(w, {"medium", "mid", "midsize", "midsized", "average"}) ||
               (w == "middle" && i + 1 < t.size() && In(t[i + 1], {"size", "sized"}))) {
      pending.medium = true;  // "the medium sized one", "the middle-sized gear"
      if (i + 1 < t.size() && In(t[i + 1], {"size", "sized"})) ++i;
    } else if (In(w, {"middle", "center", "centre", "central", "between"})) {
      pending.middle = true;
    } else if (In(w, {"first", "1st", "second", "2nd", "third", "3rd", "fourth", "4th"})) {
      pending.ordinal = In(w, {"first", "1st"})    ? 1
                        : In(w, {"second", "2nd"}) ? 2
                        : In(w, {"third", "3rd"})  ? 3
                                                   : 4;
    } else if ((w == "front" && OfIt(t, i + 1)) || (w == "behind" && ThatOne(t, i + 1))) {
      // In front of or behind the object the robot handles: "right behind it".
      pending.rel_depth = w == "front" ? +1 : -1;
      i += w == "front" ? 2 : 1;
    } else if (w == "back" && i > 0 && In(t[i - 1], {"it", "them", "go", "goes", "put", "set"})) {
      continue;  // "put it back": where it was, not the back row
    } else if (In(w, {"front", "nearest", "closest", "nearer", "closer", "back", "rear", "far",
                      "farthest", "furthest", "farther", "further", "behind"})) {
      // Near (front) is the person's side, far (back) the robot's; "you" right after, or after
      // "from" or "to" ("furthest from you", "nearest you"), turns it round.
      int depth = In(w, {"front", "nearest", "closest", "nearer", "closer"}) ? +1 : -1;
      for (size_t k = i + 1; k < t.size() && k <= i + 3; ++k) {
        if (In(t[k], {"you", "robot", "arm"})) depth = -depth;
        // Not across another noun: "behind the one you are grabbing".
        if (In(t[k], {"you", "robot", "arm", "me"}) || ClauseBreak(t[k]) || ObjectNoun(t[k])) {
          break;
        }
      }
      pending.depth = depth;
    } else {
      continue;
    }
    // A position word right after a noun ("the red bin on my left") belongs to that noun, unless
    // it begins a relation to what follows ("set the mug down on the right side of the plate").
    const bool relation_follows =
        i + 1 < t.size() && (In(t[i + 1], {"side", "of"}) ||
                             (i + 2 < t.size() && t[i + 1] == "hand" && t[i + 2] == "side"));
    if (last_noun && !relation_follows &&
        (pending.lateral || pending.middle || pending.depth || pending.rel_lateral ||
         pending.rel_depth) &&
        pending.hues.empty() && pending.size == 0 && !pending.medium && pending.lightness == 0) {
      flush(last_noun);
    }
  }
  if (!pending.Empty()) flush(last_noun ? last_noun : default_group());
  return out;
}

bool Hedged(const std::vector<std::string>& t) {
  for (size_t i = 0; i < t.size(); ++i) {
    const std::string& w = t[i];
    const std::string_view next = i + 1 < t.size() ? std::string_view(t[i + 1]) : "";
    if (In(w, {"maybe", "perhaps", "probably", "possibly", "unsure"})) return true;
    if (w == "i" && In(next, {"think", "guess", "believe", "reckon"})) return true;
    if (In(w, {"pretty", "not", "fairly"}) && In(next, {"sure", "certain"})) return true;
    if (In(w, {"might", "could"}) && next == "be") return true;
    if (w == "hard" && next == "to") return true;  // "hard to see", "hard to tell"
    // "can not really see", "cant tell", "cannot quite make out", "couldnt see"
    if (In(w, {"cant", "cannot", "couldnt"}) ||
        (w == "not" && i > 0 && In(t[i - 1], {"can", "could"}))) {
      size_t k = i + 1;
      while (k < t.size() && In(t[k], {"really", "quite", "exactly", "even"})) ++k;
      if (k < t.size() && In(t[k], {"see", "tell", "make"})) return true;
    }
  }
  return false;
}

std::string Explain(const Description& d) {
  std::vector<std::string> cues;
  for (Hue h : d.hues) cues.push_back(kHueNames[static_cast<int>(h)]);
  if (d.lightness) cues.push_back(d.lightness > 0 ? "light" : "dark");
  if (d.size) {
    cues.push_back(d.height ? (d.size > 0 ? "tall" : "short") : (d.size > 0 ? "big" : "small"));
  }
  if (d.medium) cues.push_back("medium sized");
  if (d.ordinal) cues.push_back("number " + std::to_string(d.ordinal));
  if (d.lateral) cues.push_back(d.lateral > 0 ? "right" : "left");
  if (d.middle) cues.push_back("middle");
  if (d.depth) cues.push_back(d.depth > 0 ? "front" : "back");
  if (d.rel_lateral) cues.push_back(d.rel_lateral > 0 ? "right of it" : "left of it");
  if (d.rel_depth) cues.push_back(d.rel_depth > 0 ? "in front of it" : "behind it");
  for (const std::string& l : d.landmarks) cues.push_back("next to " + l);
  for (Hue h : d.landmark_hues) {
    cues.push_back(std::string("by the ") + kHueNames[static_cast<int>(h)] + " one");
  }
  if (d.inside) cues.push_back("inside");
  if (cues.empty()) return "no cue";
  std::string out;
  for (const std::string& c : cues) out += (out.empty() ? "" : ", ") + c;
  return out;
}

std::string Explain(const Looks& l) {
  if (!l.visible) return "not in the frame";
  int top = 0;
  for (int h = 1; h < static_cast<int>(Hue::kCount); ++h) {
    if (l.hue_share[h] > l.hue_share[top]) top = h;
  }
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.0f px, mostly %s (%.2f), lightness %.3f", l.area_px,
                kHueNames[top], l.hue_share[top], l.grey_lightness);
  std::string out = buf;
  if (l.surround > 0) {
    std::snprintf(buf, sizeof buf, ", surface %.2f", l.surround);
    out += buf;
  }
  if (l.gain > 1) {
    std::snprintf(buf, sizeof buf, " (in a shadow: pixels x%.2f)", l.gain);
    out += buf;
  }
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
  // What looks say is compared among the candidates seen; one the arm hides entirely (the
  // gear in its hand) stays neutral, at the others' mean.
  size_t seen = 0;
  for (const Looks& l : looks) seen += l.visible ? 1 : 0;
  const auto add_seen = [&](std::vector<double>& f, double floor, double weight) {
    double mean = 0;
    for (size_t i = 0; i < n; ++i) mean += looks[i].visible ? f[i] / seen : 0;
    for (size_t i = 0; i < n; ++i) {
      if (!looks[i].visible) f[i] = mean;
    }
    add(f, floor, weight);
  };
  const bool comparable = seen >= 2;  // looks to compare
  std::vector<double> f(n);
  if (comparable) {
    if (!words.hues.empty()) {
      for (size_t i = 0; i < n; ++i) {
        f[i] = 0;
        for (Hue h : words.hues) {
          f[i] += looks[i].hue_share[static_cast<int>(h)];
          // A white thing's shaded sides render grey.
          if (h == Hue::kWhite) f[i] += looks[i].hue_share[static_cast<int>(Hue::kGrey)];
        }
      }
      add_seen(f, 0.03, 3.0);
    }
    if (words.lightness != 0) {
      for (size_t i = 0; i < n; ++i) f[i] = words.lightness * looks[i].grey_lightness;
      add_seen(f, 0.04, 3.0);
    }
  }
  if (words.size != 0) {
    // The perceived box's size, not the pixels' area: a far cup looks smaller to the camera.
    double mean = 0;
    for (size_t i = 0; i < n; ++i) {
      const Vec3& e = candidates[i].extents;
      f[i] = words.height ? e.z : BoxSize(e);
      mean += f[i] / n;
    }
    for (size_t i = 0; i < n; ++i) f[i] *= words.size;
    add(f, 0.10 * mean, 1.5);
  }
  if (words.medium) {
    // Nearest the middle size of everything of the kind (the current target included).
    std::vector<double> sizes;
    for (const Candidate& c : around.things) {
      if (c.category != candidates[0].category) continue;
      sizes.push_back(BoxSize(c.extents));
    }
    if (sizes.size() >= 3) {
      std::sort(sizes.begin(), sizes.end());
      const double median = sizes[sizes.size() / 2];
      for (size_t i = 0; i < n; ++i) f[i] = -std::abs(BoxSize(candidates[i].extents) - median);
      add(f, 0.10 * median, 1.5);
    }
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
  if (words.rel_lateral != 0 || words.rel_depth != 0) {
    // Beside the object the robot handles, on the side named, and the nearest such.
    const Candidate* it = nullptr;
    for (const Candidate& c : around.things) {
      if (c.id == around.current_target) it = &c;
    }
    if (it != nullptr) {
      const double towards = around.person.x >= 0 ? 1.0 : -1.0;
      for (size_t i = 0; i < n; ++i) {
        const double dx = candidates[i].pose.position.x - it->pose.position.x;
        const double dy = candidates[i].pose.position.y - it->pose.position.y;
        f[i] = -std::hypot(dx, dy) / 0.25;
        if (words.rel_lateral != 0) f[i] += std::clamp(words.rel_lateral * dy / 0.06, -1.0, 1.0);
        if (words.rel_depth != 0) {
          f[i] += std::clamp(words.rel_depth * towards * dx / 0.06, -1.0, 1.0);
        }
        if (candidates[i].id == it->id) f[i] = -3;  // not beside itself
      }
      add(f, 0.03, 2.5);
    }
  }
  if (!words.landmark_hues.empty() && comparable) {
    // By the candidate that looks most the colour named (not beside itself).
    size_t mark = 0;
    double best = -1;
    for (size_t i = 0; i < n; ++i) {
      double share = 0;
      for (Hue h : words.landmark_hues) share += looks[i].hue_share[static_cast<int>(h)];
      if (share > best) best = share, mark = i;
    }
    for (size_t i = 0; i < n; ++i) {
      const Vec3& a = candidates[i].pose.position;
      const Vec3& b = candidates[mark].pose.position;
      f[i] = i == mark ? -1.0 : -std::hypot(a.x - b.x, a.y - b.y);
    }
    add(f, 0.03, 2.0);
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
