// The reminder generator: determinism, held-out paraphrase families, coverage, and above all that
// each reminder carries what is needed to fix the mistake, in words that are true for the layout.
// The resolver below is written from the words' meaning, independently of the generator's code:
// it reads a reminder's clean text and picks the objects it describes.
#include "participant/reminders.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace h2r::participant {
namespace {

// ---------------------------------------------------------------- fixtures

ObjectInfo Obj(const std::string& id, const std::string& category, const std::string& colour,
               const std::string& shape, const std::string& size, double x, double y) {
  ObjectInfo o;
  o.id = id;
  o.category = category;
  o.color = colour;
  o.shape = shape;
  o.size = size;
  o.pose.position = {x, y, 0.8};
  o.extents = {0.08, 0.08, 0.1};
  return o;
}

PlaceInfo Place(const std::string& id, const std::string& kind, double x, double y) {
  PlaceInfo p;
  p.id = id;
  p.kind = kind;
  p.pose.position = {x, y, 0.75};
  p.extents = {0.2, 0.2, 0.1};
  return p;
}

// Three cups, two of them blue: the person's cup (cup_2, small, with a handle) needs more than
// its colour.
sim::Layout Kitchen() {
  sim::Layout k;
  k.scenario = Scenario::kKitchen;
  k.objects = {Obj("cup_0", "cup", "blue", "cylinder", "medium", 0.45, 0.25),
               Obj("cup_1", "cup", "red", "cylinder", "medium", 0.50, 0.0),
               Obj("cup_2", "cup", "blue", "handle", "small", 0.60, -0.2),
               Obj("pitcher_0", "pitcher", "white", "", "large", 0.35, -0.3),
               Obj("plate_0", "plate", "white", "", "", 0.65, 0.05)};
  k.places = {Place("plate_0", "plate", 0.65, 0.05)};
  k.truth.target_object = "cup_2";
  k.truth.target_place = "plate_0";
  k.truth.relation = Relation::kRightOf;
  k.truth.grasp = GraspPose::kSide;
  k.truth.action = ActionKind::kGrasp;
  return k;
}

sim::Layout Factory() {
  sim::Layout f;
  f.scenario = Scenario::kFactory;
  f.objects = {Obj("gear_0", "gear", "grey", "intact", "medium", 0.40, 0.20),
               Obj("gear_1", "gear", "grey", "intact", "medium", 0.50, 0.00),
               Obj("gear_2", "gear", "dark grey", "missing_teeth", "medium", 0.55, -0.15)};
  f.places = {Place("reject_bin", "reject_bin", 0.35, -0.35),
              Place("good_bin", "good_bin", 0.35, 0.35)};
  f.truth.target_object = "gear_2";
  f.truth.target_place = "reject_bin";
  f.truth.relation = Relation::kInside;
  f.truth.grasp = GraspPose::kTop;
  f.truth.action = ActionKind::kGrasp;
  return f;
}

double U(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Positions in the reachable area, at least 10 cm apart.
std::vector<Vec3> Spots(std::mt19937_64& rng, int n) {
  std::vector<Vec3> out;
  while (static_cast<int>(out.size()) < n) {
    const Vec3 p{U(rng, 0.30, 0.75), U(rng, -0.40, 0.40), 0.8};
    bool ok = true;
    for (const Vec3& q : out) ok = ok && std::hypot(p.x - q.x, p.y - q.y) > 0.10;
    if (ok) out.push_back(p);
  }
  return out;
}

// A random kitchen: 2-4 cups with colours, shapes and sizes drawn with repeats, a pitcher and
// a plate. The truth relation alternates between right and left of the plate.
sim::Layout RandomKitchen(uint64_t seed) {
  std::mt19937_64 rng(seed);
  const std::vector<std::string> colours{"blue", "red", "green", "white", "blue"};
  const std::vector<std::string> shapes{"cylinder", "handle", "tapered", "cylinder"};
  const std::vector<std::string> sizes{"small", "medium", "large", "medium"};
  const int cups = 2 + static_cast<int>(rng() % 3);
  const std::vector<Vec3> spots = Spots(rng, cups + 2);
  sim::Layout k;
  k.scenario = Scenario::kKitchen;
  k.seed = seed;
  for (int i = 0; i < cups; ++i) {
    k.objects.push_back(Obj("cup_" + std::to_string(i), "cup", colours[rng() % colours.size()],
                            shapes[rng() % shapes.size()], sizes[rng() % sizes.size()],
                            spots[i].x, spots[i].y));
  }
  k.objects.push_back(Obj("pitcher_0", "pitcher", "white", "", "large", spots[cups].x,
                          spots[cups].y));
  k.objects.push_back(Obj("plate_0", "plate", "white", "", "", spots[cups + 1].x,
                          spots[cups + 1].y));
  k.places = {Place("plate_0", "plate", spots[cups + 1].x, spots[cups + 1].y)};
  k.truth.target_object = "cup_" + std::to_string(rng() % cups);
  k.truth.target_place = "plate_0";
  k.truth.relation = seed % 2 ? Relation::kRightOf : Relation::kLeftOf;
  k.truth.grasp = GraspPose::kSide;
  return k;
}

// A random factory: 3-5 gears, the defective one darker or missing teeth (or both), two bins.
sim::Layout RandomFactory(uint64_t seed) {
  std::mt19937_64 rng(seed);
  const int gears = 3 + static_cast<int>(rng() % 3);
  const int bad = static_cast<int>(rng() % gears);
  const int how = static_cast<int>(rng() % 3);  // 0 shade, 1 teeth, 2 both
  const std::vector<Vec3> spots = Spots(rng, gears + 2);
  sim::Layout f;
  f.scenario = Scenario::kFactory;
  f.seed = seed;
  for (int i = 0; i < gears; ++i) {
    const bool d = i == bad;
    f.objects.push_back(Obj("gear_" + std::to_string(i), "gear",
                            d && how != 1 ? "dark grey" : "grey",
                            d && how != 0 ? "missing_teeth" : "intact", "medium", spots[i].x,
                            spots[i].y));
  }
  f.places = {Place("reject_bin", "reject_bin", spots[gears].x, spots[gears].y),
              Place("good_bin", "good_bin", spots[gears + 1].x, spots[gears + 1].y)};
  f.truth.target_object = "gear_" + std::to_string(bad);
  f.truth.target_place = "reject_bin";
  f.truth.relation = Relation::kInside;
  f.truth.grasp = GraspPose::kTop;
  return f;
}

// Scenes in the simulator's vocabulary (sim/scenario.cpp): cups in distinct colours whose shape
// is "mug", "tumbler" or "cup", a bottle or a pitcher, a plate and the person's seat; gears in a
// 2 x 3 grid in a tray, "silver", the defective one "dark grey" or "chipped gear", two bins of
// kind "bin" told apart by id.
sim::Layout SimLikeKitchen(uint64_t seed) {
  std::mt19937_64 rng(seed);
  sim::Layout l;
  l.scenario = Scenario::kKitchen;
  l.seed = seed;
  const double plate_y = U(rng, -0.08, 0.08);
  l.places = {Place("plate", "plate", U(rng, 0.60, 0.66), plate_y),
              Place("person_place", "seat", 1.10, plate_y)};
  l.places[1].extents = {0.5, 0.6, 0.0};
  std::vector<std::string> colours{"red", "blue", "green", "yellow", "white", "orange", "purple"};
  std::shuffle(colours.begin(), colours.end(), rng);
  const std::vector<std::pair<std::string, std::string>> variants{
      {"mug", "medium"}, {"tumbler", "medium"}, {"cup", "small"}, {"mug", "large"}};
  const int cups = 3 + static_cast<int>(rng() % 2);
  const int n = cups + 1;
  const int extra = static_cast<int>(rng() % n);
  int cup = 0;
  for (int slot = 0; slot < n; ++slot) {
    const double y = -0.37 + slot * (0.74 / (n - 1)) + U(rng, -0.015, 0.015);
    const double x = U(rng, 0.38, 0.50);
    if (slot == extra) {
      const bool bottle = rng() % 2;
      l.objects.push_back(Obj(bottle ? "bottle_1" : "pitcher_1", bottle ? "bottle" : "pitcher",
                              bottle ? "clear" : "white", bottle ? "bottle" : "pitcher", "large",
                              x, y));
    } else {
      const auto& v = variants[rng() % variants.size()];
      ++cup;
      l.objects.push_back(Obj("cup_" + std::to_string(cup), "cup", colours[cup - 1], v.first,
                              v.second, x, y));
    }
  }
  l.truth.target_object = "cup_" + std::to_string(1 + rng() % cups);
  l.truth.target_place = "plate";
  l.truth.relation = rng() % 2 ? Relation::kRightOf : Relation::kLeftOf;
  l.truth.grasp = GraspPose::kSide;
  return l;
}

sim::Layout SimLikeFactory(uint64_t seed) {
  std::mt19937_64 rng(seed);
  sim::Layout l;
  l.scenario = Scenario::kFactory;
  l.seed = seed;
  const double tx = U(rng, 0.43, 0.48), ty = U(rng, -0.05, 0.05);
  l.places.push_back(Place("tray", "tray", tx, ty));
  l.places.back().extents = {0.26, 0.34, 0.018};
  const bool reject_left = rng() % 2;
  const double bx = U(rng, 0.46, 0.54);
  l.places.push_back(Place("reject_bin", "bin", bx, reject_left ? -0.37 : 0.37));
  l.places.push_back(Place("good_bin", "bin", bx, reject_left ? 0.37 : -0.37));
  const int gears = 5 + static_cast<int>(rng() % 2);
  std::vector<int> cells{0, 1, 2, 3, 4, 5};
  std::shuffle(cells.begin(), cells.end(), rng);
  cells.resize(static_cast<size_t>(gears));
  std::sort(cells.begin(), cells.end());
  const int bad = static_cast<int>(rng() % static_cast<uint64_t>(gears));
  const bool chipped = rng() % 2;
  const std::vector<std::string> sizes{"small", "medium", "large"};
  for (int i = 0; i < gears; ++i) {
    const int cx = cells[static_cast<size_t>(i)] / 3, cy = cells[static_cast<size_t>(i)] % 3;
    const double x = tx + (cx == 0 ? -0.058 : 0.058) + U(rng, -0.006, 0.006);
    const double y = ty + (cy - 1) * 0.105 + U(rng, -0.006, 0.006);
    const bool d = i == bad;
    l.objects.push_back(Obj("gear_" + std::to_string(i + 1), "gear",
                            d && !chipped ? "dark grey" : "silver",
                            d && chipped ? "chipped gear" : "gear", sizes[rng() % 3], x, y));
  }
  l.truth.target_object = "gear_" + std::to_string(bad + 1);
  l.truth.target_place = "reject_bin";
  l.truth.relation = Relation::kInside;
  l.truth.grasp = GraspPose::kTop;
  return l;
}

// Any of the four scene generators, by seed.
sim::Layout AnyLayout(uint64_t seed) {
  switch (seed % 4) {
    case 0: return RandomFactory(seed);
    case 1: return RandomKitchen(seed);
    case 2: return SimLikeFactory(seed);
    default: return SimLikeKitchen(seed);
  }
}

// What the robot does wrong for `mistake` in `layout`.
RobotPlan MistakenPlan(const sim::Layout& l, Mistake m) {
  RobotPlan p;
  p.action = l.truth.action;
  p.target_object = l.truth.target_object;
  p.grasp = l.truth.grasp;
  p.relation = l.truth.relation;
  p.target_place = l.truth.target_place;
  const bool kitchen = l.scenario == Scenario::kKitchen;
  switch (m) {
    case Mistake::kWrongAction: p.action = ActionKind::kPush; break;
    case Mistake::kWrongRegion:
      for (const ObjectInfo& o : l.objects) {
        if (o.category == (kitchen ? "cup" : "gear") && o.id != l.truth.target_object) {
          p.target_object = o.id;
          break;
        }
      }
      break;
    case Mistake::kWrongPose: p.grasp = kitchen ? GraspPose::kTop : GraspPose::kSide; break;
    case Mistake::kWrongSpatialRelation:
      if (kitchen) {
        p.relation = l.truth.relation == Relation::kRightOf ? Relation::kLeftOf
                                                            : Relation::kRightOf;
      } else {
        p.target_place = "good_bin";
      }
      break;
    case Mistake::kNone: break;
  }
  return p;
}

const std::vector<Mistake> kMistakes{Mistake::kWrongAction, Mistake::kWrongRegion,
                                     Mistake::kWrongPose, Mistake::kWrongSpatialRelation};

// ---------------------------------------------------------------- the resolver

std::vector<std::string> Tokens(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    const char l = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (std::isalnum(static_cast<unsigned char>(l)) || l == '\'') {
      cur.push_back(l);
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(cur);
  for (std::string& t : out) {
    if (t == "gray") t = "grey";
    if (t.size() > 2 && t.compare(t.size() - 2, 2, "'s") == 0) t.resize(t.size() - 2);
  }
  return out;
}

// Positions where the word sequence `phrase` starts in `t`.
std::vector<size_t> Find(const std::vector<std::string>& t,
                         const std::vector<std::string>& phrase) {
  std::vector<size_t> out;
  for (size_t i = 0; i + phrase.size() <= t.size(); ++i) {
    if (std::equal(phrase.begin(), phrase.end(), t.begin() + static_cast<long>(i))) {
      out.push_back(i);
    }
  }
  return out;
}

// Whether `phrase` occurs in `t`, ignoring "the" (terse writers drop it).
bool Has(const std::vector<std::string>& t, const std::string& phrase) {
  auto no_the = [](std::vector<std::string> w) {
    w.erase(std::remove(w.begin(), w.end(), "the"), w.end());
    return w;
  };
  return !Find(no_the(t), no_the(Tokens(phrase))).empty();
}

std::string CategoryOfWord(const std::string& w) {
  static const std::map<std::string, std::string> k{
      {"cup", "cup"},         {"mug", "cup"},       {"glass", "cup"},   {"tumbler", "cup"},
      {"beaker", "cup"},      {"gear", "gear"},     {"cog", "gear"},    {"part", "gear"},
      {"sprocket", "gear"},   {"cogwheel", "gear"}, {"bin", "bin"},     {"box", "bin"},
      {"container", "bin"},   {"crate", "bin"},     {"tub", "bin"},     {"plate", "plate"},
      {"dish", "plate"},      {"saucer", "plate"},  {"pitcher", "pitcher"}, {"jug", "pitcher"},
      {"carafe", "pitcher"}, {"bottle", "bottle"}};
  const auto it = k.find(w);
  return it == k.end() ? "" : it->second;
}

struct Thing {
  std::string id, category, colour, shape, size, kind;
  Vec3 p;
};

std::vector<Thing> Things(const sim::Layout& l) {
  std::vector<Thing> out;
  for (const ObjectInfo& o : l.objects) {
    out.push_back({o.id, o.category, o.color, o.shape, o.size, "", o.pose.position});
  }
  for (const PlaceInfo& p : l.places) {
    if (std::none_of(out.begin(), out.end(), [&](const Thing& t) { return t.id == p.id; })) {
      const bool bin = p.kind.find("bin") != std::string::npos;
      // The simulator tells its bins apart by id ("reject_bin", kind "bin").
      out.push_back({p.id, bin ? "bin" : p.kind, "", "", "", p.kind + " " + p.id,
                     p.pose.position});
    }
  }
  return out;
}

// +1 for the robot's left (+y) ... as the words say: "your left" is +y, "my left" is -y.
double WorldLeft(const std::string& who, const std::string& side) {
  const double s = side == "left" ? 1.0 : -1.0;
  return who == "your" ? s : -s;
}

int SizeRank(const std::string& s) {
  return s == "small" ? 1 : s == "medium" ? 2 : s == "large" ? 3 : -1;
}

// The words of a reminder that describe what it is about: the reference when one was said
// (a reminder may also name the object the robot took, or where the object goes).
std::string ReferenceOf(const GeneratedReminder& r) {
  return r.reference.empty() ? r.clean_text : r.reference;
}

// The objects of `category` that the reminder's words single out.
std::vector<std::string> Resolve(const std::string& text, const sim::Layout& layout,
                                 const std::string& category) {
  const std::vector<std::string> t = Tokens(text);
  const std::vector<Thing> all = Things(layout);
  std::vector<Thing> c;
  for (const Thing& x : all) {
    if (x.category == category) c.push_back(x);
  }
  auto keep = [&](auto pred) {
    std::vector<Thing> k;
    for (const Thing& x : c) {
      if (pred(x)) k.push_back(x);
    }
    c = k;
  };
  // Colour: the longest colour names mentioned ("dark grey" is not "grey").
  std::set<std::string> colours, mentioned;
  for (const Thing& x : c) {
    if (!x.colour.empty()) colours.insert(x.colour);
  }
  std::vector<std::pair<size_t, size_t>> covered;  // [start, end) of longer matches
  std::vector<std::string> by_length(colours.begin(), colours.end());
  std::sort(by_length.begin(), by_length.end(),
            [](const std::string& a, const std::string& b) { return a.size() > b.size(); });
  for (const std::string& col : by_length) {
    const std::vector<std::string> words = Tokens(col);
    for (size_t at : Find(t, words)) {
      const bool inside = std::any_of(covered.begin(), covered.end(), [&](const auto& r) {
        return at >= r.first && at + words.size() <= r.second;
      });
      if (!inside) {
        mentioned.insert(col);
        covered.push_back({at, at + words.size()});
      }
    }
  }
  if (!mentioned.empty()) keep([&](const Thing& x) { return mentioned.count(x.colour) > 0; });
  // Shape.
  // Shape: each cue names the shapes it fits; several cues narrow down together.
  const std::set<std::string> defective{"missing_teeth", "chipped gear"};
  const std::set<std::string> handled{"handle", "mug"};
  const std::vector<std::pair<std::string, std::set<std::string>>> shape_cues{
      {"missing teeth", defective}, {"teeth missing", defective}, {"broken", defective},
      {"damaged", defective},       {"chipped", defective},       {"all its teeth", {"intact"}},
      {"intact", {"intact"}},       {"complete", {"intact"}},     {"handle", handled},
      {"handled", handled},         {"mug", handled},             {"tumbler", {"tumbler"}},
      {"glass", {"tumbler"}},       {"tall", {"tumbler"}},        {"straight", {"cylinder"}},
      {"cylindrical", {"cylinder"}}, {"tapered", {"tapered"}},    {"sloped sides", {"tapered"}}};
  for (const auto& [cue, fits] : shape_cues) {
    if (Has(t, cue)) keep([&](const Thing& x) { return fits.count(x.shape) > 0; });
  }
  if (Has(t, "darker")) keep([](const Thing& x) { return x.colour.rfind("dark ", 0) == 0; });
  // Size, named or compared.
  std::set<std::string> sizes;
  for (const auto& [w, s] : std::vector<std::pair<std::string, std::string>>{
           {"small", "small"}, {"little", "small"}, {"medium", "medium"}, {"mid sized", "medium"},
           {"large", "large"},
           {"big", "large"}}) {
    if (Has(t, w)) sizes.insert(s);
  }
  if (!sizes.empty()) keep([&](const Thing& x) { return sizes.count(x.size) > 0; });
  int compare = 0;
  for (const char* w : {"smaller", "smallest"}) compare = Has(t, w) ? -1 : compare;
  for (const char* w : {"bigger", "biggest", "larger", "largest"}) {
    compare = Has(t, w) ? 1 : compare;
  }
  if (compare != 0 && !c.empty()) {
    int best = compare < 0 ? 100 : -100;
    for (const Thing& x : c) {
      const int r = SizeRank(x.size);
      best = compare < 0 ? std::min(best, r) : std::max(best, r);
    }
    keep([&](const Thing& x) { return SizeRank(x.size) == best; });
  }
  // Kind of bin.
  if (category == "bin") {
    const bool reject = Has(t, "reject") || Has(t, "rejects") || Has(t, "scrap") ||
                        Has(t, "bad parts") || Has(t, "defective");
    const bool good = Has(t, "good parts") || Has(t, "the good ones") || Has(t, "good bin") ||
                      Has(t, "good box") || Has(t, "good container");
    if (reject) keep([](const Thing& x) { return x.kind.find("reject") != std::string::npos; });
    if (good) keep([](const Thing& x) { return x.kind.find("good") != std::string::npos; });
  }
  // One relation on what is left: an ordinal, a side, a distance, or a landmark.
  auto lateral = [](const Thing& x, const std::string& who, const std::string& side) {
    return x.p.y * WorldLeft(who, side);  // larger = further towards that side
  };
  const std::map<std::string, int> ordinals{{"first", 1}, {"second", 2}, {"third", 3},
                                            {"fourth", 4}};
  for (size_t i = 0; i < t.size(); ++i) {
    int k = 0;
    if (ordinals.count(t[i])) k = ordinals.at(t[i]);
    if (t[i] == "number" && i + 1 < t.size() &&
        std::isdigit(static_cast<unsigned char>(t[i + 1][0]))) {
      k = std::stoi(t[i + 1]);
    }
    if (k == 0) continue;
    for (size_t j = i + 1; j + 1 < t.size() && j < i + 8; ++j) {
      if ((t[j] == "your" || t[j] == "my") && (t[j + 1] == "left" || t[j + 1] == "right")) {
        std::vector<Thing> s = c;
        std::sort(s.begin(), s.end(), [&](const Thing& a, const Thing& b) {
          return lateral(a, t[j], t[j + 1]) > lateral(b, t[j], t[j + 1]);
        });
        if (k > static_cast<int>(s.size())) return {};
        return {s[static_cast<size_t>(k - 1)].id};
      }
    }
  }
  auto extreme = [&](auto score) {
    std::vector<std::string> out;
    const Thing* best = nullptr;
    for (const Thing& x : c) {
      if (!best || score(x) > score(*best)) best = &x;
    }
    if (best) out.push_back(best->id);
    return out;
  };
  // Distance to the speaker (+x) or the robot (-x): the sign of x that is "more".
  double depth = 0;
  for (const auto& [phrase, sign] : std::vector<std::pair<std::string, double>>{
           {"closest to me", 1},       {"nearest me", 1},          {"nearest to me", 1},
           {"in front of me", 1},      {"furthest from me", -1},   {"farthest from me", -1},
           {"farthest away from me", -1}, {"closest to you", -1},  {"nearest you", -1},
           {"nearest to you", -1},     {"furthest from you", 1},   {"farthest from you", 1},
           {"farthest away from you", 1}}) {
    if (Has(t, phrase)) depth = sign;
  }
  for (size_t i = 0; i + 1 < t.size(); ++i) {
    if ((t[i] == "your" || t[i] == "my") && (t[i + 1] == "left" || t[i + 1] == "right")) {
      auto side = [&](const Thing& x) { return lateral(x, t[i], t[i + 1]); };
      if (depth == 0) return extreme(side);
      // "on your left closest to me": the column furthest to that side, then along x.
      double top = -1e9;
      for (const Thing& x : c) top = std::max(top, side(x));
      keep([&](const Thing& x) { return side(x) >= top - 0.03; });
      return extreme([&](const Thing& x) { return depth * x.p.x; });
    }
  }
  if (depth != 0) return extreme([&](const Thing& x) { return depth * x.p.x; });
  // A landmark of another category.
  for (size_t i = 0; i < t.size(); ++i) {
    size_t j = i;
    if (t[i] == "next" && i + 1 < t.size() && t[i + 1] == "to") j = i + 2;
    else if (t[i] == "closest" && i + 1 < t.size() && t[i + 1] == "to") j = i + 2;
    else if (t[i] == "near" || t[i] == "by" || t[i] == "beside") j = i + 1;
    else continue;
    if (j < t.size() && t[j] == "the") ++j;
    if (j >= t.size()) continue;
    const std::string lc = CategoryOfWord(t[j]);
    if (lc.empty() || lc == category) continue;
    const Thing* lm = nullptr;
    for (const Thing& x : all) {
      if (x.category == lc) lm = &x;
    }
    if (!lm) continue;
    return extreme([&](const Thing& x) {
      return -std::hypot(x.p.x - lm->p.x, x.p.y - lm->p.y);
    });
  }
  std::vector<std::string> ids;
  for (const Thing& x : c) ids.push_back(x.id);
  return ids;
}

ReminderContext Ctx(const sim::Layout& l, Mistake m) { return {l, m, MistakenPlan(l, m)}; }

// Damerau (optimal string alignment) distance.
int EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::vector<int>> d(a.size() + 1, std::vector<int>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    for (size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                          d[i - 1][j - 1] + (a[i - 1] != b[j - 1])});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

std::vector<std::string> Words(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == ' ') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

// ---------------------------------------------------------------- tests

TEST(Reminders, SameSeedSameReminders) {
  const sim::Layout k = Kitchen();
  for (Mistake m : kMistakes) {
    std::mt19937_64 a(42), b(42);
    const WritingStyle s = WritingStyle::FromSeed(7);
    for (int i = 0; i < 50; ++i) {
      const GeneratedReminder ra = GenerateReminder(Ctx(k, m), s, Split::kTrain, a);
      const GeneratedReminder rb = GenerateReminder(Ctx(k, m), s, Split::kTrain, b);
      EXPECT_EQ(ra.text, rb.text);
      EXPECT_EQ(ra.family, rb.family);
    }
  }
  std::mt19937_64 a(1), b(2);
  std::set<std::string> sa, sb;
  for (int i = 0; i < 20; ++i) {
    sa.insert(GenerateReminder(Ctx(k, Mistake::kWrongRegion), WritingStyle::FromSeed(3),
                               Split::kTrain, a).text);
    sb.insert(GenerateReminder(Ctx(k, Mistake::kWrongRegion), WritingStyle::FromSeed(3),
                               Split::kTrain, b).text);
  }
  EXPECT_NE(sa, sb);
}

TEST(Reminders, StyleFromSeedIsDeterministicAndInRange) {
  std::set<int> viewpoints;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const WritingStyle a = WritingStyle::FromSeed(seed), b = WritingStyle::FromSeed(seed);
    EXPECT_EQ(a.politeness, b.politeness);
    EXPECT_EQ(a.typo_rate, b.typo_rate);
    for (double p : {a.politeness, a.urgency, a.verbosity, a.hedging, a.filler_rate,
                     a.reorder_rate, a.hard_rate, a.lowercase, a.terse, a.viewpoint_switch}) {
      EXPECT_GE(p, 0.0);
      EXPECT_LE(p, 1.0);
    }
    EXPECT_LE(a.typo_rate, 0.06);
    viewpoints.insert(static_cast<int>(a.viewpoint));
  }
  EXPECT_EQ(viewpoints.size(), 2u);  // some say "your left", some "my left"
  EXPECT_NE(WritingStyle::FromSeed(1).politeness, WritingStyle::FromSeed(2).politeness);
}

TEST(Reminders, FamiliesAreDisjointBetweenSplits) {
  const std::vector<std::string> train = Families(Split::kTrain);
  const std::vector<std::string> test = Families(Split::kTest);
  ASSERT_FALSE(train.empty());
  ASSERT_FALSE(test.empty());
  const std::set<std::string> tr(train.begin(), train.end());
  EXPECT_EQ(tr.size(), train.size());
  for (const std::string& f : test) {
    EXPECT_EQ(tr.count(f), 0u) << f;
    bool known = false;
    EXPECT_EQ(SplitOfFamily(f, &known), Split::kTest);
    EXPECT_TRUE(known);
  }
  for (const std::string& f : train) EXPECT_EQ(SplitOfFamily(f), Split::kTrain);
  bool known = true;
  SplitOfFamily("no_such_family", &known);
  EXPECT_FALSE(known);
}

// Both splits have frames for every scenario x mistake and phrasings for every attribute kind,
// and generation uses only its own split's families, reaching all of them.
TEST(Reminders, BothSplitsCoverEveryScenarioMistakeAndAttribute) {
  const std::vector<FamilyInfo> all = AllFamilies();
  for (Split split : {Split::kTrain, Split::kTest}) {
    for (Scenario sc : {Scenario::kKitchen, Scenario::kFactory}) {
      for (Mistake m : kMistakes) {
        const bool any = std::any_of(all.begin(), all.end(), [&](const FamilyInfo& f) {
          return !f.is_reference && f.split == split && f.mistake == m &&
                 (sc == Scenario::kKitchen ? f.kitchen : f.factory);
        });
        EXPECT_TRUE(any) << Name(sc) << " " << Name(m);
      }
    }
    for (int a = 0; a < kNumAttributeKinds; ++a) {
      const bool any = std::any_of(all.begin(), all.end(), [&](const FamilyInfo& f) {
        return f.is_reference && f.split == split && static_cast<int>(f.attribute) == a;
      });
      EXPECT_TRUE(any) << Name(static_cast<AttributeKind>(a));
    }
  }
  // Empirically, over random scenes and participants.
  for (Split split : {Split::kTrain, Split::kTest}) {
    std::set<std::string> used;
    std::set<AttributeKind> kinds;
    std::mt19937_64 rng(split == Split::kTrain ? 11 : 12);
    for (uint64_t seed = 0; seed < 400; ++seed) {
      const sim::Layout l = AnyLayout(seed);
      for (Mistake m : kMistakes) {
        const GeneratedReminder r =
            GenerateReminder(Ctx(l, m), WritingStyle::FromSeed(seed), split, rng);
        ASSERT_TRUE(r.error.empty()) << r.error;
        ASSERT_FALSE(r.text.empty());
        EXPECT_EQ(SplitOfFamily(r.family), split) << r.family;
        used.insert(r.family);
        if (!r.ref_family.empty()) {
          EXPECT_EQ(SplitOfFamily(r.ref_family), split) << r.ref_family;
          used.insert(r.ref_family);
        }
        kinds.insert(r.attributes.begin(), r.attributes.end());
        // No template residue, no doubled or dangling spaces.
        EXPECT_EQ(r.clean_text.find_first_of("{}[]()~"), std::string::npos) << r.clean_text;
        EXPECT_EQ(r.clean_text.find("  "), std::string::npos) << r.clean_text;
        EXPECT_NE(r.clean_text.front(), ' ');
        EXPECT_NE(r.clean_text.back(), ' ');
        EXPECT_EQ(r.clean_text.find(" ,"), std::string::npos) << r.clean_text;
      }
    }
    for (const std::string& f : Families(split)) EXPECT_EQ(used.count(f), 1u) << "unused: " << f;
    EXPECT_EQ(kinds.size(), static_cast<size_t>(kNumAttributeKinds));
  }
}

// wrong_region: the words pick exactly the person's cup / the defective gear, over random
// scenes (shared colours, shared shapes, crowded tables), every style and both splits.
TEST(Reminders, RegionReferenceSinglesOutTheTarget) {
  std::mt19937_64 rng(5);
  int checked = 0;
  for (uint64_t seed = 0; seed < 600; ++seed) {
    const sim::Layout l = AnyLayout(seed);
    const std::string category = l.scenario == Scenario::kKitchen ? "cup" : "gear";
    for (Split split : {Split::kTrain, Split::kTest}) {
      const GeneratedReminder r = GenerateReminder(Ctx(l, Mistake::kWrongRegion),
                                                   WritingStyle::FromSeed(seed * 3 + 1), split,
                                                   rng);
      ASSERT_TRUE(r.error.empty()) << r.error;
      EXPECT_EQ(r.focus, l.truth.target_object);
      const std::vector<std::string> got = Resolve(ReferenceOf(r), l, category);
      EXPECT_EQ(got, std::vector<std::string>{l.truth.target_object})
          << "seed " << seed << ": \"" << r.clean_text << "\" (" << r.ref_family << ")";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 1200);
}

// The hand-made kitchen: colour alone is not enough (two blue cups), so every description of
// cup_2 adds something, and none says only "the blue cup".
TEST(Reminders, SharedColourNeedsAnotherAttribute) {
  const sim::Layout k = Kitchen();
  std::mt19937_64 rng(9);
  WritingStyle s;
  s.prefer_colour = 5;  // loves colours
  s.typo_rate = 0;
  for (int i = 0; i < 300; ++i) {
    const GeneratedReminder r =
        GenerateReminder(Ctx(k, Mistake::kWrongRegion), s, i % 2 ? Split::kTest : Split::kTrain,
                         rng);
    ASSERT_TRUE(r.error.empty());
    ASSERT_FALSE(r.attributes.empty());
    if (r.attributes.size() == 1) {
      EXPECT_NE(r.attributes[0], AttributeKind::kColour) << r.text;
    }
    EXPECT_EQ(Resolve(ReferenceOf(r), k, "cup"), std::vector<std::string>{"cup_2"}) << r.text;
  }
}

// Six identical gears in a 2 x 3 grid: a corner gear can only be named by its column and row
// ("the gear on your left closest to me"); a middle one cannot be named at all.
TEST(Reminders, GridCornersNeedColumnAndRow) {
  sim::Layout f = Factory();
  f.objects.clear();
  for (int i = 0; i < 6; ++i) {
    const double x = 0.45 + (i / 3 == 0 ? -0.058 : 0.058) + 0.003 * (i % 2);
    const double y = (i % 3 - 1) * 0.105 - 0.004 * (i % 2);
    f.objects.push_back(Obj("gear_" + std::to_string(i), "gear", "silver", "gear", "medium", x, y));
  }
  std::mt19937_64 rng(29);
  WritingStyle s;
  s.typo_rate = 0;
  int corners = 0;
  for (int target : {0, 2, 3, 5}) {
    f.truth.target_object = "gear_" + std::to_string(target);
    for (int i = 0; i < 100; ++i) {
      s.viewpoint = i % 2 ? Viewpoint::kRobot : Viewpoint::kPerson;
      const GeneratedReminder r = GenerateReminder(Ctx(f, Mistake::kWrongRegion), s,
                                                   i % 3 ? Split::kTrain : Split::kTest, rng);
      ASSERT_TRUE(r.error.empty()) << r.error;
      // Colour or size may be added (true but no help): position is what names it.
      ASSERT_FALSE(r.attributes.empty());
      EXPECT_EQ(r.attributes.front(), AttributeKind::kPosition);
      EXPECT_EQ(Resolve(ReferenceOf(r), f, "gear"), std::vector<std::string>{f.truth.target_object})
          << r.clean_text;
      const std::vector<std::string> t = Tokens(r.clean_text);
      corners += (Has(t, "left") || Has(t, "right")) && (Has(t, "me") || Has(t, "you"));
    }
  }
  EXPECT_EQ(corners, 400);
  f.truth.target_object = "gear_1";  // the middle of the far row
  const GeneratedReminder r =
      GenerateReminder(Ctx(f, Mistake::kWrongRegion), s, Split::kTrain, rng);
  EXPECT_TRUE(r.text.empty());
  EXPECT_NE(r.error.find("gear_1"), std::string::npos);
}

// wrong_spatial_relation: every "your/my left/right" names the true side of the plate, and the
// factory reminder names the reject bin uniquely.
TEST(Reminders, SpatialWordsAreTrue) {
  std::mt19937_64 rng(13);
  int sides = 0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    const sim::Layout k = seed % 2 ? RandomKitchen(seed) : SimLikeKitchen(seed);
    // The person's right of the plate is the robot's left (+y).
    const double truth_left = k.truth.relation == Relation::kRightOf ? 1 : -1;
    for (Split split : {Split::kTrain, Split::kTest}) {
      const GeneratedReminder r = GenerateReminder(Ctx(k, Mistake::kWrongSpatialRelation),
                                                   WritingStyle::FromSeed(seed), split, rng);
      ASSERT_TRUE(r.error.empty()) << r.error;
      EXPECT_EQ(r.focus, k.truth.target_place);
      const std::vector<std::string> t = Tokens(ReferenceOf(r));
      int said = 0;
      for (size_t i = 0; i + 1 < t.size(); ++i) {
        if ((t[i] == "your" || t[i] == "my") && (t[i + 1] == "left" || t[i + 1] == "right")) {
          EXPECT_EQ(WorldLeft(t[i], t[i + 1]), truth_left) << r.clean_text;
          ++said;
        }
      }
      EXPECT_GE(said, 1) << "no side named: " << r.clean_text;
      EXPECT_TRUE(Has(t, "plate") || Has(t, "dish") || Has(t, "saucer")) << r.clean_text;
      sides += said;
    }
    const sim::Layout f = seed % 2 ? RandomFactory(seed) : SimLikeFactory(seed);
    for (Split split : {Split::kTrain, Split::kTest}) {
      const GeneratedReminder r = GenerateReminder(Ctx(f, Mistake::kWrongSpatialRelation),
                                                   WritingStyle::FromSeed(seed), split, rng);
      ASSERT_TRUE(r.error.empty()) << r.error;
      EXPECT_EQ(r.focus, "reject_bin");
      EXPECT_EQ(Resolve(ReferenceOf(r), f, "bin"), std::vector<std::string>{"reject_bin"})
          << r.clean_text;
    }
  }
  EXPECT_GE(sides, 800);
}

// Behind the plate (towards the robot) and in front of it (towards the person).
TEST(Reminders, DepthRelationsNameTheRightSide) {
  std::mt19937_64 rng(19);
  for (Relation rel : {Relation::kBehind, Relation::kInFrontOf}) {
    sim::Layout k = Kitchen();
    k.truth.relation = rel;
    const bool behind = rel == Relation::kBehind;
    for (int i = 0; i < 200; ++i) {
      ReminderContext ctx = Ctx(k, Mistake::kWrongSpatialRelation);
      ctx.plan.relation = behind ? Relation::kInFrontOf : Relation::kBehind;
      const GeneratedReminder r = GenerateReminder(ctx, WritingStyle::FromSeed(i),
                                                   i % 2 ? Split::kTest : Split::kTrain, rng);
      ASSERT_TRUE(r.error.empty());
      const std::vector<std::string> t = Tokens(ReferenceOf(r));
      const bool robot_side = Has(t, "your side") || Has(t, "closer to you") ||
                              Has(t, "between you and") || Has(t, "nearer to you");
      const bool person_side = Has(t, "my side") || Has(t, "closer to me") ||
                               Has(t, "and me") || Has(t, "nearer to me");
      EXPECT_EQ(robot_side, behind) << r.clean_text;
      EXPECT_EQ(person_side, !behind) << r.clean_text;
      EXPECT_FALSE(Has(t, "left") || Has(t, "right")) << r.clean_text;
    }
  }
}

// "my left" and "your left" follow the participant's viewpoint.
TEST(Reminders, ViewpointIsConsistent) {
  const sim::Layout k = Kitchen();
  for (Viewpoint v : {Viewpoint::kRobot, Viewpoint::kPerson}) {
    WritingStyle s;
    s.viewpoint = v;
    s.viewpoint_switch = 0;
    s.typo_rate = 0;
    std::mt19937_64 rng(3);
    for (int i = 0; i < 200; ++i) {
      const GeneratedReminder r =
          GenerateReminder(Ctx(k, i % 2 ? Mistake::kWrongSpatialRelation : Mistake::kWrongRegion),
                           s, i % 3 ? Split::kTrain : Split::kTest, rng);
      const std::vector<std::string> t = Tokens(r.clean_text);
      for (size_t j = 0; j + 1 < t.size(); ++j) {
        if (t[j + 1] == "left" || t[j + 1] == "right") {
          EXPECT_NE(t[j], v == Viewpoint::kRobot ? "my" : "your") << r.clean_text;
        }
      }
    }
  }
}

// wrong_pose says how to hold it; wrong_action says to pick it up.
TEST(Reminders, PoseAndActionCarryTheFix) {
  std::mt19937_64 rng(17);
  for (uint64_t seed = 0; seed < 300; ++seed) {
    const bool kitchen = seed % 2;  // AnyLayout: odd seeds are kitchens
    const sim::Layout l = AnyLayout(seed);
    ASSERT_EQ(l.scenario == Scenario::kKitchen, kitchen);
    const Split split = seed % 3 ? Split::kTrain : Split::kTest;
    const WritingStyle s = WritingStyle::FromSeed(seed);
    const GeneratedReminder pose = GenerateReminder(Ctx(l, Mistake::kWrongPose), s, split, rng);
    ASSERT_TRUE(pose.error.empty());
    const std::vector<std::string> t = Tokens(pose.clean_text);
    if (kitchen) {  // truth: side grasp
      EXPECT_TRUE(Has(t, "from the side") || Has(t, "by the side") || Has(t, "by the handle") ||
                  Has(t, "by handle") || Has(t, "around the middle") || Has(t, "around middle"))
          << pose.clean_text;
    } else {  // truth: top grasp
      EXPECT_TRUE(Has(t, "from the top") || Has(t, "from top") || Has(t, "from above") ||
                  Has(t, "by the middle") || Has(t, "by middle") || Has(t, "by the hub") ||
                  Has(t, "by hub"))
          << pose.clean_text;
    }
    const GeneratedReminder act = GenerateReminder(Ctx(l, Mistake::kWrongAction), s, split, rng);
    ASSERT_TRUE(act.error.empty());
    const std::vector<std::string> a = Tokens(act.clean_text);
    EXPECT_TRUE(Has(a, "pick") || Has(a, "grab") || Has(a, "lift") || Has(a, "take") ||
                Has(a, "grasp"))
        << act.clean_text;
  }
}

TEST(Reminders, TypoRateIsAsAsked) {
  const sim::Layout f = Factory();
  for (double rate : {0.0, 0.03, 0.06}) {
    WritingStyle s;
    s.typo_rate = rate;
    s.hard_rate = 0;
    std::mt19937_64 rng(21);
    long words = 0, changed = 0, counted = 0;
    for (int i = 0; i < 2000; ++i) {
      const GeneratedReminder r =
          GenerateReminder(Ctx(f, kMistakes[static_cast<size_t>(i % 4)]), s, Split::kTrain, rng);
      const std::vector<std::string> clean = Words(r.clean_text), typed = Words(r.text);
      ASSERT_EQ(clean.size(), typed.size());
      EXPECT_EQ(static_cast<int>(clean.size()), r.words);
      for (size_t j = 0; j < clean.size(); ++j) {
        if (clean[j] != typed[j]) {
          ++changed;
          EXPECT_EQ(EditDistance(clean[j], typed[j]), 1) << clean[j] << " -> " << typed[j];
        }
      }
      words += static_cast<long>(clean.size());
      counted += r.typos;
    }
    EXPECT_EQ(changed, counted);
    const double measured = static_cast<double>(changed) / static_cast<double>(words);
    // Words of one letter never slip, so the measured rate sits a little under the asked one.
    EXPECT_GE(measured, rate * 0.6) << rate;
    EXPECT_LE(measured, rate * 1.2 + 1e-9) << rate;
  }
}

// Deliberately hard but fair: a rare synonym ("tumbler", "sprocket"), or a colour misspelled by
// one keystroke ("bleu").
TEST(Reminders, HardCasesAreFair) {
  const sim::Layout f = Factory();
  WritingStyle s;
  s.hard_rate = 1;
  s.typo_rate = 0;
  s.prefer_colour = 5;
  s.prefer_shape = s.prefer_position = s.prefer_ordinal = s.prefer_landmark = 0.01;
  std::mt19937_64 rng(23);
  int rare = 0, misspelt = 0;
  const std::set<std::string> rare_words{"sprocket", "cogwheel"};
  for (int i = 0; i < 400; ++i) {
    const GeneratedReminder r =
        GenerateReminder(Ctx(f, Mistake::kWrongRegion), s, Split::kTrain, rng);
    ASSERT_TRUE(r.error.empty());
    // The clean text still singles out the defective gear.
    EXPECT_EQ(Resolve(ReferenceOf(r), f, "gear"), std::vector<std::string>{"gear_2"}) << r.text;
    const std::vector<std::string> clean = Words(r.clean_text), typed = Words(r.text);
    ASSERT_EQ(clean.size(), typed.size());
    int diffs = 0;
    for (size_t j = 0; j < clean.size(); ++j) {
      if (clean[j] == typed[j]) continue;
      ++diffs;
      std::string c = Tokens(clean[j]).empty() ? "" : Tokens(clean[j])[0];
      EXPECT_TRUE(c == "grey" || c == "gray") << clean[j] << " -> " << typed[j];
      EXPECT_EQ(EditDistance(clean[j], typed[j]), 1);
    }
    const std::vector<std::string> t = Tokens(r.clean_text);
    const bool has_rare = std::any_of(t.begin(), t.end(),
                                      [&](const std::string& w) { return rare_words.count(w); });
    if (r.hard) {
      EXPECT_TRUE(has_rare || diffs == 1) << r.text;
    } else {
      EXPECT_EQ(diffs, 0);
    }
    rare += has_rare;
    misspelt += diffs;
  }
  EXPECT_GT(rare, 50);
  EXPECT_GT(misspelt, 50);
}

TEST(Reminders, Variety) {
  const sim::Layout k = Kitchen();
  const sim::Layout f = Factory();
  for (const sim::Layout* l : {&k, &f}) {
    for (Mistake m : kMistakes) {
      // 500 participants on one case.
      std::mt19937_64 rng(31);
      std::set<std::string> texts, clean;
      for (uint64_t p = 0; p < 500; ++p) {
        const GeneratedReminder r =
            GenerateReminder(Ctx(*l, m), WritingStyle::FromSeed(p), Split::kTrain, rng);
        texts.insert(r.text);
        clean.insert(Tokens(r.clean_text).empty() ? "" : r.clean_text);
      }
      EXPECT_GE(texts.size(), 200u) << Name(l->scenario) << " " << Name(m);
      EXPECT_GE(clean.size(), 150u) << Name(l->scenario) << " " << Name(m);
      // One participant, 500 times: still varied.
      std::set<std::string> one;
      const WritingStyle s = WritingStyle::FromSeed(77);
      for (int i = 0; i < 500; ++i) {
        one.insert(GenerateReminder(Ctx(*l, m), s, Split::kTest, rng).text);
      }
      EXPECT_GE(one.size(), 60u) << Name(l->scenario) << " " << Name(m);
    }
  }
}

TEST(Reminders, BadInputIsReportedNotCrashed) {
  std::mt19937_64 rng(1);
  const WritingStyle s;
  sim::Layout k = Kitchen();
  GeneratedReminder r = GenerateReminder(Ctx(k, Mistake::kNone), s, Split::kTrain, rng);
  EXPECT_TRUE(r.text.empty());
  EXPECT_NE(r.error.find("mistake"), std::string::npos) << r.error;

  sim::Layout missing = Kitchen();
  missing.truth.target_object = "cup_9";
  r = GenerateReminder(Ctx(missing, Mistake::kWrongRegion), s, Split::kTrain, rng);
  EXPECT_NE(r.error.find("target_object"), std::string::npos) << r.error;

  sim::Layout no_place = Kitchen();
  no_place.truth.target_place = "plate_7";
  r = GenerateReminder(Ctx(no_place, Mistake::kWrongSpatialRelation), s, Split::kTrain, rng);
  EXPECT_NE(r.error.find("target_place"), std::string::npos) << r.error;

  // Two identical cups at the same spot cannot be told apart.
  sim::Layout twins = Kitchen();
  twins.objects = {Obj("cup_0", "cup", "blue", "cylinder", "medium", 0.5, 0.1),
                   Obj("cup_1", "cup", "blue", "cylinder", "medium", 0.5, 0.1)};
  twins.truth.target_object = "cup_0";
  r = GenerateReminder(Ctx(twins, Mistake::kWrongRegion), s, Split::kTrain, rng);
  EXPECT_TRUE(r.text.empty());
  EXPECT_NE(r.error.find("cup_0"), std::string::npos) << r.error;
}

// Odd scenes (empty names, duplicate ids, piles at one spot, unknown categories, no places)
// give a reminder or an error, never a crash or an empty text without an error.
TEST(Reminders, OddScenesNeverCrash) {
  std::mt19937_64 rng(37);
  const std::vector<std::string> cats{"cup", "", "gear", "Bowl_Large", "bin", "plate", "??"};
  const std::vector<std::string> words{"", "blue", "dark_grey", "chipped gear", "mug", "x y"};
  int texts = 0, errors = 0;
  for (int i = 0; i < 500; ++i) {
    sim::Layout l;
    l.scenario = i % 2 ? Scenario::kKitchen : Scenario::kFactory;
    const int n = static_cast<int>(rng() % 5);
    for (int j = 0; j < n; ++j) {
      const double x = rng() % 3 ? U(rng, 0.3, 0.75) : 0.5;
      l.objects.push_back(Obj(rng() % 4 ? "o" + std::to_string(j) : "o0", cats[rng() % cats.size()],
                              words[rng() % words.size()], words[rng() % words.size()],
                              words[rng() % words.size()], x, rng() % 3 ? U(rng, -0.4, 0.4) : 0));
    }
    if (rng() % 2) l.places.push_back(Place("p0", rng() % 2 ? "plate" : "bin", 0.6, 0.0));
    l.truth.target_object = rng() % 4 ? "o0" : "missing";
    l.truth.target_place = rng() % 3 ? "p0" : "";
    l.truth.relation = static_cast<Relation>(rng() % 6);
    for (Mistake m : kMistakes) {
      ReminderContext ctx{l, m, MistakenPlan(l, m)};
      const GeneratedReminder r =
          GenerateReminder(ctx, WritingStyle::FromSeed(rng()), Split::kTrain, rng);
      EXPECT_NE(r.text.empty(), r.error.empty()) << r.text << " / " << r.error;
      EXPECT_EQ(r.clean_text.find("  "), std::string::npos) << r.clean_text;
      texts += !r.text.empty();
      errors += !r.error.empty();
    }
  }
  EXPECT_GT(texts, 100);
  EXPECT_GT(errors, 100);
}

// A few reminders, printed for a person to read (the figures the other tests check).
TEST(Reminders, Samples) {
  const sim::Layout k = Kitchen();
  const sim::Layout f = Factory();
  std::mt19937_64 rng(2);
  for (const sim::Layout* l : {&k, &f}) {
    for (Mistake m : kMistakes) {
      for (Split split : {Split::kTrain, Split::kTest}) {
        const GeneratedReminder r =
            GenerateReminder(Ctx(*l, m), WritingStyle::FromSeed(rng()), split, rng);
        EXPECT_FALSE(r.text.empty());
        std::printf("%-8s %-23s %-5s %-18s %s\n", std::string(Name(l->scenario)).c_str(),
                    std::string(Name(m)).c_str(), split == Split::kTrain ? "train" : "test",
                    r.family.c_str(), r.text.c_str());
      }
    }
  }
}

}  // namespace
}  // namespace h2r::participant
