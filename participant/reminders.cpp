#include "participant/reminders.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <initializer_list>
#include <utility>

namespace h2r::participant {
namespace {

// Two positions closer than this along an axis are not told apart by "left", "nearest", ...
constexpr double kMargin = 0.04;
// Objects within this lateral distance of each other stand in one column (a grid's column);
// the next column must be at least kColumnGap away.
constexpr double kColumn = 0.03;
constexpr double kColumnGap = 0.06;
// A landmark ("the cup next to the pitcher") is used only this close to the target.
constexpr double kLandmarkRange = 0.25;
constexpr int kMaxDepth = 12;  // template nesting guard

// ---------------------------------------------------------------- small helpers

bool Chance(double p, std::mt19937_64& rng) {
  if (p <= 0) return false;
  if (p >= 1) return true;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < p;
}

size_t Index(size_t n, std::mt19937_64& rng) {
  return std::uniform_int_distribution<size_t>(0, n - 1)(rng);
}

template <typename T>
const T& Pick(const std::vector<T>& v, std::mt19937_64& rng) {
  return v[Index(v.size(), rng)];
}

std::string_view Pick(std::initializer_list<std::string_view> v, std::mt19937_64& rng) {
  return *(v.begin() + Index(v.size(), rng));
}

// Lower case, '_' and '-' as spaces, single spaces, trimmed: "Dark_Grey" -> "dark grey".
std::string Normalise(std::string_view s) {
  std::string out;
  bool space = false;
  for (char c : s) {
    if (c == '_' || c == '-' || std::isspace(static_cast<unsigned char>(c))) {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

bool Contains(std::string_view s, std::string_view part) {
  return s.find(part) != std::string_view::npos;
}

double Dist2d(const Vec3& a, const Vec3& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// ---------------------------------------------------------------- the scene as words

// An object or place as a person can name it.
struct Entity {
  std::string id;
  std::string noun;       // canonical category: cup, gear, bin, plate, pitcher, ...
  std::string qualifier;  // what kind of bin: "reject", "good parts"; "" when none
  std::string colour, shape, size;  // normalised; "" when unknown
  Vec3 p;
  Vec3 extents;
  bool place = false;  // a place (plate, bin, seat, tray) rather than a movable object
};

std::string CanonicalNoun(std::string_view category) {
  const std::string c = Normalise(category);
  if (Contains(c, "bin") || Contains(c, "box") || Contains(c, "container")) return "bin";
  if (Contains(c, "cup") || Contains(c, "mug") || Contains(c, "glass")) return "cup";
  if (Contains(c, "gear") || Contains(c, "cog")) return "gear";
  if (Contains(c, "plate") || Contains(c, "dish")) return "plate";
  if (Contains(c, "pitcher") || Contains(c, "jug")) return "pitcher";
  const size_t sp = c.rfind(' ');
  return sp == std::string::npos ? c : c.substr(sp + 1);
}

// "reject_bin" -> "reject", "good_parts_bin" -> "good parts"; falls back to the id.
std::string QualifierOf(std::string_view kind, std::string_view id, std::string_view noun) {
  for (std::string_view source : {kind, id}) {
    std::string words = Normalise(source);
    std::string out;
    size_t start = 0;
    while (start <= words.size()) {
      size_t end = words.find(' ', start);
      if (end == std::string::npos) end = words.size();
      const std::string w = words.substr(start, end - start);
      const bool is_noun = w == noun || w == "bin" || w == "box" || w == "container";
      const bool is_number = !w.empty() && std::all_of(w.begin(), w.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c));
      });
      if (!w.empty() && !is_noun && !is_number) out += (out.empty() ? "" : " ") + w;
      start = end + 1;
    }
    if (!out.empty()) return out;
  }
  return "";
}

std::vector<Entity> BuildEntities(const sim::Layout& layout) {
  std::vector<Entity> out;
  for (const ObjectInfo& o : layout.objects) {
    Entity e;
    e.id = o.id;
    e.noun = CanonicalNoun(o.category);
    if (e.noun == "bin") e.qualifier = QualifierOf(o.category, o.id, e.noun);
    e.colour = Normalise(o.color);
    e.shape = Normalise(o.shape);
    e.size = Normalise(o.size);
    e.p = o.pose.position;
    e.extents = o.extents;
    out.push_back(std::move(e));
  }
  for (const PlaceInfo& pl : layout.places) {
    if (std::any_of(out.begin(), out.end(), [&](const Entity& e) { return e.id == pl.id; })) {
      continue;  // an object that is also a place: the object has more to describe
    }
    Entity e;
    e.id = pl.id;
    e.noun = CanonicalNoun(pl.kind.empty() ? pl.id : pl.kind);
    if (e.noun == "bin") e.qualifier = QualifierOf(pl.kind, pl.id, e.noun);
    e.p = pl.pose.position;
    e.extents = pl.extents;
    e.place = true;
    out.push_back(std::move(e));
  }
  return out;
}

const Entity* Find(const std::vector<Entity>& all, std::string_view id) {
  for (const Entity& e : all) {
    if (e.id == id) return &e;
  }
  return nullptr;
}

// ---------------------------------------------------------------- lexicon

struct NounWords {
  std::string_view noun;
  std::vector<std::string_view> common;  // first ones more often (repeated on purpose)
  std::vector<std::string_view> rare;    // deliberately hard but fair
};
const std::vector<NounWords>& Nouns() {
  static const std::vector<NounWords> k{
      {"cup", {"cup"}, {"beaker"}},
      {"gear", {"gear", "gear", "gear", "cog", "part"}, {"sprocket", "cogwheel"}},
      {"bin", {"bin", "bin", "box", "container"}, {"crate", "tub"}},
      {"plate", {"plate", "plate", "dish"}, {"saucer"}},
      {"pitcher", {"pitcher", "jug"}, {"carafe"}},
  };
  return k;
}

std::string NounWord(std::string_view noun, bool rare, std::mt19937_64& rng) {
  for (const NounWords& n : Nouns()) {
    if (n.noun != noun) continue;
    return std::string(rare && !n.rare.empty() ? Pick(n.rare, rng) : Pick(n.common, rng));
  }
  return std::string(noun);
}

bool HasRareNoun(std::string_view noun) {
  for (const NounWords& n : Nouns()) {
    if (n.noun == noun) return !n.rare.empty();
  }
  return false;
}

struct ShapeWords {
  std::vector<std::string_view> keys;
  std::vector<std::string_view> adjective;  // "the broken gear"
  std::vector<std::string_view> with;       // "the gear with missing teeth"
  std::vector<std::string_view> nouns;      // the shape is itself a name: "the mug"
};
const std::vector<ShapeWords>& Shapes() {
  static const std::vector<ShapeWords> k{
      {{"chipped gear", "missing teeth", "missing tooth", "toothless", "defective gear"},
       {"chipped", "broken", "damaged"},
       {"missing teeth", "teeth missing", "some teeth missing", "a few teeth missing"}, {}},
      {{"broken", "defective", "damaged"}, {"broken", "damaged"}, {"broken teeth"}, {}},
      {{"chipped"}, {"chipped"}, {"a chipped edge"}, {}},
      {{"cracked"}, {"cracked"}, {"a crack"}, {}},
      {{"worn"}, {"worn", "worn out"}, {"worn teeth"}, {}},
      {{"intact", "complete", "full", "normal", "standard", "regular"},
       {"intact", "complete"},
       {"all its teeth"}, {}},
      {{"mug", "handle", "with handle", "handled"}, {"handled"}, {"a handle", "the handle"},
       {"mug"}},
      {{"tumbler"}, {"tall"}, {}, {"tumbler", "glass"}},
      {{"no handle", "plain", "without handle", "handleless"}, {"plain"}, {"no handle"}, {}},
      {{"cylinder", "cylindrical", "straight"},
       {"straight", "cylindrical"},
       {"straight sides"},
       {}},
      {{"tapered", "cone", "conical"}, {"tapered"}, {"sloped sides"}, {}},
  };
  return k;
}

const ShapeWords* ShapeOf(std::string_view shape) {
  for (const ShapeWords& s : Shapes()) {
    for (std::string_view key : s.keys) {
      if (key == shape) return &s;
    }
  }
  return nullptr;
}

bool HasHandle(std::string_view shape) {
  const ShapeWords* s = ShapeOf(shape);
  return s != nullptr && s->keys.front() == "mug";
}

// A shape says something about an object when it is not just its category ("gear" gear).
bool Describable(const Entity& e) { return !e.shape.empty() && e.shape != e.noun; }

// The word for an object of `noun` whose shape is `shape`: its shape's own name ("mug",
// "tumbler") or its category's, never another shape's name.
std::string ObjectWord(std::string_view noun, std::string_view shape, bool rare,
                       std::mt19937_64& rng) {
  const ShapeWords* s = ShapeOf(shape);
  if (!rare && s != nullptr && !s->nouns.empty() && Chance(0.6, rng)) {
    return std::string(Pick(s->nouns, rng));
  }
  return NounWord(noun, rare, rng);
}

std::string ShapeAdjective(std::string_view shape, std::mt19937_64& rng) {
  const ShapeWords* s = ShapeOf(shape);
  return s ? std::string(Pick(s->adjective, rng)) : std::string(shape);
}

// "" when the shape has no "with ..." form.
std::string ShapeWith(std::string_view shape, std::mt19937_64& rng) {
  const ShapeWords* s = ShapeOf(shape);
  return s && !s->with.empty() ? std::string(Pick(s->with, rng)) : std::string();
}

// Size names in order; -1 for an unknown name.
int SizeRank(std::string_view size) {
  static const std::array<std::pair<std::string_view, int>, 9> k{{{"tiny", 0},
                                                                  {"small", 1},
                                                                  {"short", 1},
                                                                  {"little", 1},
                                                                  {"medium", 2},
                                                                  {"large", 3},
                                                                  {"big", 3},
                                                                  {"tall", 3},
                                                                  {"huge", 4}}};
  for (const auto& [name, rank] : k) {
    if (name == size) return rank;
  }
  return -1;
}

std::string SizeWord(std::string_view size, std::mt19937_64& rng) {
  if (size == "small") return std::string(Pick({"small", "small", "little"}, rng));
  if (size == "large" || size == "big") return std::string(Pick({"large", "big", "big"}, rng));
  if (size == "medium") return std::string(Pick({"medium", "medium sized", "mid sized"}, rng));
  return std::string(size);
}

std::string ColourWord(std::string_view colour, std::mt19937_64& rng) {
  std::string c(colour);
  const size_t pos = c.find("grey");
  if (pos != std::string::npos && Chance(0.3, rng)) c.replace(pos, 4, "gray");
  return c;
}

std::string QualifierWord(std::string_view qualifier, bool as_for, std::mt19937_64& rng) {
  if (Contains(qualifier, "reject") || Contains(qualifier, "scrap") ||
      Contains(qualifier, "defect") || Contains(qualifier, "bad")) {
    return std::string(as_for ? Pick({"rejects", "bad parts", "defective parts", "scrap"}, rng)
                              : Pick({"reject", "reject", "scrap", "rejects"}, rng));
  }
  if (Contains(qualifier, "good") || Contains(qualifier, "ok") || Contains(qualifier, "pass")) {
    return std::string(as_for ? Pick({"good parts", "the good ones"}, rng)
                              : Pick({"good parts", "good"}, rng));
  }
  return as_for ? qualifier.empty() ? std::string() : std::string(qualifier) + " parts"
                : std::string(qualifier);
}

// ---------------------------------------------------------------- families

struct Family {
  std::string_view name;
  Split split;
  bool kitchen, factory;
  Mistake mistake;
  std::vector<std::string_view> templates;
};

// Template syntax: [a|b|c] one of, (x) optional (probability = verbosity), {slot} a phrase,
// {P} politeness spot before an imperative, {H} hedge spot before a statement, '~' a clause
// boundary (clauses may be reordered and are joined with the writer's punctuation).
const std::vector<Family>& Frames() {
  using M = Mistake;
  constexpr Split kTr = Split::kTrain, kTe = Split::kTest;
  static const std::vector<Family> k{
      // ---- wrong action
      {"x_action_contrast", kTr, true, true, M::kWrongAction,
       {"{dont} ~ {P}{do}", "{P}{do} ~ {dont}", "no ~ {dont} ~ {P}{do}"}},
      {"x_action_state", kTr, true, true, M::kWrongAction,
       {"{H}{bad} ~ {P}{do}", "{H}{bad} ~ you [need|have] to {do}"}},
      {"k_action_spill", kTr, true, false, M::kWrongAction,
       {"[careful|whoa] ~ {H}{conseq} ~ {P}{do}", "{H}{conseq} ~ {P}{do} (instead)"}},
      {"f_action_pick", kTr, false, true, M::kWrongAction,
       {"{P}{do} ~ [don't|do not] [push|shove] the {n} [around|along|across the table]",
        "{P}{do} instead of pushing {it}"}},
      {"x_action_plain", kTr, true, true, M::kWrongAction, {"{P}{do}", "{P}just {do}"}},
      {"x_action_compound", kTr, true, true, M::kWrongAction,
       {"{dont} ~ {P}{do} ~ [and|then] [put|drop|set] it {dest}",
        "{P}{do} and [put|take|bring] it {dest} ~ {dont}", "{bad} ~ {P}{do}, it goes {dest}",
        "no ~ {P}{do} ~ {dont} ~ it [goes|belongs] {dest}"}},
      {"x_action_figure", kTr, true, true, M::kWrongAction,
       {"{figure} ~ {P}{do}", "{P}{do} ~ {figure}"}},
      {"x_action_question", kTe, true, true, M::kWrongAction,
       {"why are you [pushing|shoving] {it}? ~ {P}{do}",
        "what are you doing? ~ {P}{do}, don't push"}},
      {"x_action_should", kTe, true, true, M::kWrongAction,
       {"you [should|are supposed to] {do}, not push {it}",
        "{H}[pushing|shoving] won't work ~ {P}{do}"}},
      {"k_action_over", kTe, true, false, M::kWrongAction,
       {"the {n} is going to [fall over|tip over|spill] ~ {P}{do}",
        "{P}just {do} ~ you'll spill (the water)"}},
      {"f_action_lift", kTe, false, true, M::kWrongAction,
       {"{P}[lift|pick up] the {n} [rather than pushing|instead of sliding] it",
        "{P}{do} ~ no sliding"}},
      {"x_action_how", kTe, true, true, M::kWrongAction,
       {"that's not how you do it ~ {P}{do}", "[use the gripper|use your hand] ~ {P}{do}"}},
      {"x_action_and_then", kTe, true, true, M::kWrongAction,
       {"{dont}, {do} and [carry|move] it {dest}",
        "[the idea is to|you need to|you're supposed to] {do} and [place|leave] it {dest}"}},
      {"x_action_metaphor", kTe, true, true, M::kWrongAction,
       {"[come on|seriously|hey] ~ {figure} ~ {do}", "{figure}, {do} (please)"}},
      // ---- wrong region
      {"x_region_contrast", kTr, true, true, M::kWrongRegion,
       {"[no no|no|nope] ~ [not that one|wrong {n}|not that {n}] ~ {ref}",
        "[wrong {n}|not that {n}|not that one] ~ {P}{do}"}},
      {"x_region_want", kTr, true, true, M::kWrongRegion,
       {"I [want|meant|asked for] {ref}",
        "{H}that's [the wrong {n}|not the right {n}] ~ I [want|meant] {ref}"}},
      {"k_region_mine", kTr, true, false, M::kWrongRegion,
       {"that's not my {n} ~ mine is {ref}",
        "{H}[that one isn't mine|that's someone else's {n}] ~ {P}{do}"}},
      {"f_region_defect", kTr, false, true, M::kWrongRegion,
       {"{H}that {n} is fine ~ the [bad|defective|faulty] one is {ref}",
        "not that one, it's [fine|good] ~ {P}{do}"}},
      {"x_region_plain", kTr, true, true, M::kWrongRegion, {"{ref}", "{P}{do}"}},
      {"x_region_compound", kTr, true, true, M::kWrongRegion,
       {"[not that one|wrong {n}] ~ {P}{do} ~ [and|then] [put|drop|set] it {dest}",
        "{P}{do} and [put|bring] it {dest}", "not {wrongref} ~ {ref} ~ [it goes|put it] {dest}"}},
      {"x_region_negref", kTr, true, true, M::kWrongRegion,
       {"[not|no, not] {wrongref} ~ {ref}",
        "{wrongref} is [wrong|not it|not the one] ~ I [want|meant] {ref}",
        "[don't take|leave] {wrongref} ~ {P}{do}", "{ref}, not {wrongref}"}},
      {"k_region_reason", kTr, true, false, M::kWrongRegion,
       {"[I drink from|I always use|I've been drinking from] {ref}", "{ref} is mine ~ {P}{do}",
        "that's not mine ~ I [drink from|use] {ref}"}},
      {"f_region_reason", kTr, false, true, M::kWrongRegion,
       {"{ref} is the [defective|faulty|bad] one",
        "[look at|check] {ref} ~ it's [defective|faulty|no good]",
        "{wrongref} is [fine|ok|good] ~ {ref} is [the faulty one|the bad one]"}},
      {"x_region_other", kTe, true, true, M::kWrongRegion,
       {"the other {n}! ~ {ref}", "{P}[go for|use|switch to] {ref} instead"}},
      {"x_region_question", kTe, true, true, M::kWrongRegion,
       {"why that one? ~ I [meant|said] {ref}",
        "[are you sure?|is that the right one?] ~ it should be {ref}"}},
      {"k_region_switch", kTe, true, false, M::kWrongRegion,
       {"[oops|oh no], [that {n} isn't mine|you're going for the wrong {n}] ~ {P}{do}",
        "my {n} is {ref}"}},
      {"f_region_reject", kTe, false, true, M::kWrongRegion,
       {"you're [picking|grabbing|going for] a good {n} ~ the one to reject is {ref}",
        "[leave that one|that one's ok] ~ {P}{do}, it's the defective one"}},
      {"x_region_instead", kTe, true, true, M::kWrongRegion,
       {"[I didn't mean that one|not the one I wanted] ~ {ref}", "{ref}, not that one"}},
      {"x_region_negate", kTe, true, true, M::kWrongRegion,
       {"[you want|you need] {ref}, [not|and not] {wrongref}",
        "[forget|skip] {wrongref} ~ [go for|use] {ref} [and put it|then set it] {dest}"}},
      {"k_region_drink", kTe, true, false, M::kWrongRegion,
       {"[my drink|my water] is in {ref}", "[the one I use|my usual one] is {ref}"}},
      {"f_region_broken", kTe, false, true, M::kWrongRegion,
       {"[the faulty part|the defective one|the bad part] is {ref}",
        "{wrongref} looks fine ~ [the problem is|it's] {ref}"}},
      // ---- wrong pose
      {"x_pose_contrast", kTr, true, true, M::kWrongPose,
       {"[careful|watch out] ~ you're [holding|grabbing] {it} {badgrip} ~ {P}{hold}",
        "not {badgrip} ~ {P}{hold}"}},
      {"x_pose_conseq", kTr, true, true, M::kWrongPose,
       {"{H}{conseq} ~ {P}{hold}", "{P}{hold} (or {conseq})"}},
      {"k_pose_upright", kTr, true, false, M::kWrongPose,
       {"keep {it} upright ~ {P}{hold}", "{P}{hold} so it stays upright"}},
      {"f_pose_teeth", kTr, false, true, M::kWrongPose,
       {"don't [hold|grab] the {n} {badgrip} ~ {P}{hold}",
        "[that grip|holding it {badgrip}] will make it slip ~ {P}{hold}"}},
      {"x_pose_plain", kTr, true, true, M::kWrongPose, {"{P}{hold}", "{hold}(, please)"}},
      {"x_pose_compound", kTr, true, true, M::kWrongPose,
       {"not {badgrip} ~ {P}{hold} ~ [and|then] [put|set] it {dest}",
        "[careful|watch it] ~ {P}{hold} and [bring|take] it {dest}",
        "{conseq} ~ {hold}, then [put|drop] it {dest}"}},
      {"x_pose_grip", kTe, true, true, M::kWrongPose,
       {"[wrong grip|bad grip|that grip is wrong] ~ {P}[hold|grab|grip] {it} {fix} instead",
        "{H}you need a different grip ~ {P}{hold}"}},
      {"x_pose_better", kTe, true, true, M::kWrongPose,
       {"[better|safer] to [hold|grab] {it} {fix}", "{P}try [holding|grabbing] {it} {fix}"}},
      {"k_pose_spill", kTe, true, false, M::kWrongPose,
       {"[the water will spill|you'll spill everything] ~ {P}{hold}",
        "{H}it's going to tip ~ [hold|take] {it} {fix}, not {badgrip}"}},
      {"f_pose_slip", kTe, false, true, M::kWrongPose,
       {"[that won't hold|it won't hold like that] ~ {P}[pick it up|take it] {fix}",
        "{H}the {n} is going to [slip|fall] ~ {P}{hold}"}},
      {"x_pose_then", kTe, true, true, M::kWrongPose,
       {"{hold} [before|and then] you [move|carry] it {dest}",
        "[wrong grip|bad grip], {hold} ~ it [goes|belongs] {dest}"}},
      {"x_pose_change", kTe, true, true, M::kWrongPose,
       {"[change|adjust|fix] your grip ~ {P}{hold}", "{H}you should hold {it} {fix}"}},
      // ---- wrong spatial relation
      {"k_place_side", kTr, true, false, M::kWrongSpatialRelation,
       {"{wrongplace} ~ {P}{put}", "{P}{put} ~ {wrongplace}"}},
      {"k_place_there", kTr, true, false, M::kWrongSpatialRelation,
       {"{P}{put}", "{H}it goes {rel}"}},
      {"f_bin_wrong", kTr, false, true, M::kWrongSpatialRelation,
       {"{wrongplace} ~ {ref}", "{wrongplace} ~ {P}{put}"}},
      {"f_bin_goes", kTr, false, true, M::kWrongSpatialRelation,
       {"{H}[it|the {n}|that one] goes in {ref}", "{P}{put}"}},
      {"k_place_neg", kTr, true, false, M::kWrongSpatialRelation,
       {"[don't put|do not put|not] {it} {wrongdest} ~ {P}{put}", "{P}{put}, not {wrongdest}"}},
      {"f_bin_neg", kTr, false, true, M::kWrongSpatialRelation,
       {"[don't|do not] [put|drop|throw] {it} {wrongdest} ~ {P}{put}",
        "not {wrongdest} ~ it [goes|belongs] {rel}",
        "{H}[it's defective|that one's faulty|it's a bad part] ~ {P}{put}"}},
      {"k_place_move", kTe, true, false, M::kWrongSpatialRelation,
       {"{wrongplace}! ~ {P}[move|shift] {it} {rel}", "not there ~ it should go {rel}"}},
      {"k_place_want", kTe, true, false, M::kWrongSpatialRelation,
       {"I [want|need] {it} {rel}",
        "{H}that's not where it goes ~ [set|place] {it} down {rel}"}},
      {"f_bin_other", kTe, false, true, M::kWrongSpatialRelation,
       {"[the other {bn}|other one]! ~ {ref}", "{wrongplace}, {H}it belongs in {ref}"}},
      {"f_bin_reject", kTe, false, true, M::kWrongSpatialRelation,
       {"defective [parts|ones] go [in|into] {ref}",
        "{P}[move|take] {it} (over) to {ref} instead"}},
      {"k_place_instead", kTe, true, false, M::kWrongSpatialRelation,
       {"{rel}, [not|instead of] {wrongdest}",
        "[you're putting|you put] {it} {wrongdest} ~ [it should be|I want it] {rel}"}},
      {"f_bin_instead", kTe, false, true, M::kWrongSpatialRelation,
       {"[you're dropping|you're putting] {it} {wrongdest} ~ it should go {rel}",
        "{rel}, not {wrongdest}"}},
  };
  return k;
}

struct RefFamily {
  std::string_view name;
  Split split;
  AttributeKind kind;
};
const std::vector<RefFamily>& RefFamilies() {
  using A = AttributeKind;
  static const std::vector<RefFamily> k{
      {"ref_colour_pre", Split::kTrain, A::kColour},
      {"ref_colour_rel", Split::kTest, A::kColour},
      {"ref_shape_pre", Split::kTrain, A::kShape},
      {"ref_shape_rel", Split::kTest, A::kShape},
      {"ref_size_pre", Split::kTrain, A::kSize},
      {"ref_size_rel", Split::kTest, A::kSize},
      {"ref_position_on", Split::kTrain, A::kPosition},
      {"ref_position_over", Split::kTest, A::kPosition},
      {"ref_ordinal_from", Split::kTrain, A::kOrdinal},
      {"ref_ordinal_count", Split::kTest, A::kOrdinal},
      {"ref_landmark_next", Split::kTrain, A::kLandmark},
      {"ref_landmark_by", Split::kTest, A::kLandmark},
      {"ref_kind_pre", Split::kTrain, A::kKind},
      {"ref_kind_for", Split::kTest, A::kKind},
  };
  return k;
}

std::string_view RefFamilyName(AttributeKind kind, Split split) {
  for (const RefFamily& f : RefFamilies()) {
    if (f.kind == kind && f.split == split) return f.name;
  }
  return "";
}

// ---------------------------------------------------------------- referring expressions

// Where a target lies among its kind, from the speaker's viewpoint.
enum class Direction { kLeft, kRight, kNearMe, kFarFromMe, kNearYou, kFarFromYou };

struct Description {
  bool colour = false, shape = false, size = false, kind = false;  // intrinsic attributes
  enum class Rel { kNone, kPosition, kOrdinal, kLandmark } rel = Rel::kNone;
  Direction direction = Direction::kLeft;  // kPosition; kLeft/kRight for kOrdinal
  // kPosition in two steps: the column on `direction`'s side, then the one in it nearest or
  // furthest ("the gear on your left closest to me").
  bool has_depth = false;
  Direction depth = Direction::kNearMe;
  int ordinal = 0;                         // kOrdinal: 1-based from `direction`'s side
  const Entity* landmark = nullptr;        // kLandmark
  // -1 / +1: the target is the smaller / larger of two sharing its other attributes; -2 / +2:
  // the smallest / largest of more. Only without a relation.
  int size_extreme = 0;
  // The target's colour is the only "dark ..." one among its kind: "the darker gear".
  bool colour_darkest = false;
  double weight = 1;
};

// +: further to the speaker's left.
double Lateral(const Vec3& p, Viewpoint v) { return v == Viewpoint::kRobot ? p.y : -p.y; }

// +: more in the named direction ("nearest me" = largest x, ...).
double Score(const Vec3& p, Direction d, Viewpoint v) {
  switch (d) {
    case Direction::kLeft: return Lateral(p, v);
    case Direction::kRight: return -Lateral(p, v);
    case Direction::kNearMe:
    case Direction::kFarFromYou: return p.x;
    case Direction::kNearYou:
    case Direction::kFarFromMe: return -p.x;
  }
  return 0;
}

std::vector<const Entity*> FilterIntrinsic(const std::vector<const Entity*>& pool,
                                           const Entity& target, const Description& d) {
  std::vector<const Entity*> out;
  for (const Entity* e : pool) {
    if (d.colour && e->colour != target.colour) continue;
    if (d.shape && e->shape != target.shape) continue;
    if (d.size && e->size != target.size) continue;
    if (d.kind && e->qualifier != target.qualifier) continue;
    out.push_back(e);
  }
  return out;
}

// True when the relational part picks `target` out of `set` (which holds it) with margin.
bool RelationHolds(const std::vector<const Entity*>& set, const Entity& target,
                   const Description& d, Viewpoint v) {
  switch (d.rel) {
    case Description::Rel::kNone: return set.size() == 1;
    case Description::Rel::kPosition: {
      if (d.has_depth) {
        double top = -1e9;
        for (const Entity* e : set) top = std::max(top, Score(e->p, d.direction, v));
        std::vector<const Entity*> column;
        for (const Entity* e : set) {
          const double s = Score(e->p, d.direction, v);
          if (s >= top - kColumn) {
            column.push_back(e);
          } else if (s > top - kColumnGap) {
            return false;  // no clear column
          }
        }
        if (column.size() < 2 || std::find(column.begin(), column.end(), &target) == column.end()) {
          return false;  // a lone column needs no depth; the target must stand in it
        }
        const double t = Score(target.p, d.depth, v);
        for (const Entity* e : column) {
          if (e != &target && Score(e->p, d.depth, v) > t - kMargin) return false;
        }
        return true;
      }
      const double t = Score(target.p, d.direction, v);
      if (set.size() == 1) {
        // Only an absolute side reads true for a lone object ("the blue cup on your left").
        return (d.direction == Direction::kLeft || d.direction == Direction::kRight) &&
               t > kMargin;
      }
      for (const Entity* e : set) {
        if (e != &target && Score(e->p, d.direction, v) > t - kMargin) return false;
      }
      return true;
    }
    case Description::Rel::kOrdinal: {
      if (set.size() < 3) return false;
      std::vector<double> s;
      for (const Entity* e : set) s.push_back(Score(e->p, d.direction, v));
      std::sort(s.begin(), s.end(), std::greater<>());
      for (size_t i = 1; i < s.size(); ++i) {
        if (s[i - 1] - s[i] < kMargin) return false;
      }
      return static_cast<int>(s.size()) >= d.ordinal &&
             s[static_cast<size_t>(d.ordinal - 1)] == Score(target.p, d.direction, v);
    }
    case Description::Rel::kLandmark: {
      const double t = Dist2d(target.p, d.landmark->p);
      if (t > kLandmarkRange) return false;
      for (const Entity* e : set) {
        if (e == &target) continue;
        const double o = Dist2d(e->p, d.landmark->p);
        if (o < t + kMargin || o < 1.4 * t) return false;
      }
      return true;
    }
  }
  return false;
}

// Every true, unique description of `target` among `pool` (its kind) with one or two
// attributes, weighted by the writer's preferences.
std::vector<Description> Candidates(const Entity& target, const std::vector<const Entity*>& pool,
                                    const std::vector<Entity>& all, const WritingStyle& style,
                                    Viewpoint v) {
  // Intrinsic options.
  struct Intr {
    bool Description::*flag;
    double weight;
  };
  std::vector<Intr> intrinsic;
  if (!target.colour.empty()) intrinsic.push_back({&Description::colour, style.prefer_colour});
  if (Describable(target)) intrinsic.push_back({&Description::shape, style.prefer_shape});
  if (!target.size.empty()) intrinsic.push_back({&Description::size, style.prefer_size});
  if (!target.qualifier.empty()) intrinsic.push_back({&Description::kind, 1.5});
  // Relational options.
  std::vector<Description> relational;
  relational.push_back(Description{});
  for (Direction d : {Direction::kLeft, Direction::kRight, Direction::kNearMe,
                      Direction::kFarFromMe, Direction::kNearYou, Direction::kFarFromYou}) {
    Description r;
    r.rel = Description::Rel::kPosition;
    r.direction = d;
    const bool lateral = d == Direction::kLeft || d == Direction::kRight;
    r.weight = style.prefer_position * (lateral ? 1.0 : 0.5);
    relational.push_back(r);
  }
  for (Direction d : {Direction::kLeft, Direction::kRight}) {
    for (Direction depth : {Direction::kNearMe, Direction::kFarFromMe, Direction::kNearYou,
                            Direction::kFarFromYou}) {
      Description r;
      r.rel = Description::Rel::kPosition;
      r.direction = d;
      r.has_depth = true;
      r.depth = depth;
      r.weight = style.prefer_position * 0.4;
      relational.push_back(r);
    }
  }
  for (Direction d : {Direction::kLeft, Direction::kRight}) {
    for (int k = 1; k <= 4; ++k) {
      Description r;
      r.rel = Description::Rel::kOrdinal;
      r.direction = d;
      r.ordinal = k;
      r.weight = style.prefer_ordinal;
      relational.push_back(r);
    }
  }
  for (const Entity& e : all) {
    if (e.noun == target.noun || e.noun.empty() || e.noun == "seat") continue;
    // Not what the target stands in or on (the tray the gears lie in).
    if (std::abs(target.p.x - e.p.x) < e.extents.x / 2 &&
        std::abs(target.p.y - e.p.y) < e.extents.y / 2) {
      continue;
    }
    const bool unique_noun = std::count_if(all.begin(), all.end(), [&](const Entity& o) {
                               return o.noun == e.noun;
                             }) == 1;
    if (!unique_noun) continue;
    Description r;
    r.rel = Description::Rel::kLandmark;
    r.landmark = &e;
    r.weight = style.prefer_landmark;
    relational.push_back(r);
  }
  // Combine: up to two attributes in all, at most one relational.
  std::vector<Description> out;
  const size_t n = intrinsic.size();
  for (size_t mask = 0; mask < (size_t{1} << n); ++mask) {
    const int bits = std::popcount(mask);
    if (bits > 2) continue;
    for (const Description& r : relational) {
      const int total = bits + (r.rel == Description::Rel::kNone ? 0 : 1);
      if (total == 0 || total > 2) continue;
      Description d = r;
      double w = r.rel == Description::Rel::kNone ? 1.0 : r.weight;
      for (size_t i = 0; i < n; ++i) {
        if (mask & (size_t{1} << i)) {
          d.*(intrinsic[i].flag) = true;
          w *= intrinsic[i].weight;
        }
      }
      const std::vector<const Entity*> set = FilterIntrinsic(pool, target, d);
      if (!RelationHolds(set, target, d, v)) continue;
      d.weight = w * (total == 2 ? 0.5 : 1.0);
      if (d.colour && target.colour.rfind("dark ", 0) == 0) {
        d.colour_darkest = std::count_if(pool.begin(), pool.end(), [](const Entity* e) {
                             return e->colour.rfind("dark ", 0) == 0;
                           }) == 1;
      }
      if (d.size && d.rel == Description::Rel::kNone && SizeRank(target.size) >= 0) {
        // "the smaller cup": among those that share the other attributes, the target is the
        // only one of the smallest (largest) known size.
        Description others = d;
        others.size = false;
        const int t = SizeRank(target.size);
        int below = 0, above = 0, same = 0;
        for (const Entity* e : FilterIntrinsic(pool, target, others)) {
          const int r = SizeRank(e->size);
          if (r < 0) { below = above = 1000; break; }
          below += r < t;
          above += r > t;
          same += r == t;
        }
        const int scale = below + above + same == 2 ? 1 : 2;  // "smaller" or "smallest"
        if (same == 1 && below == 0 && above > 0) d.size_extreme = -scale;
        if (same == 1 && above == 0 && below > 0) d.size_extreme = +scale;
      }
      if (d.weight <= 0) d.weight = 1e-3;
      out.push_back(d);
    }
  }
  return out;
}

int AttributeCount(const Description& d) {
  return d.colour + d.shape + d.size + d.kind + (d.rel != Description::Rel::kNone);
}

// ---------------------------------------------------------------- typing noise

// QWERTY neighbours of a lower-case letter.
std::string_view Neighbours(char c) {
  static const std::array<std::string_view, 26> k{
      "qwsz", "vghn", "xdfv", "serfcx", "wsdr", "drtgvc", "ftyhbv", "gyujnb", "ujko",
      "huikmn", "jiolm", "kop", "njk", "bhjm", "iklp", "ol", "wa", "edft", "awedxz",
      "rfgy", "yhji", "cfgb", "qase", "zsdc", "tghu", "asx"};
  return c >= 'a' && c <= 'z' ? k[static_cast<size_t>(c - 'a')] : std::string_view();
}

// One typing slip in the letters of `w`; returns false when nothing changed.
bool Slip(std::string* w, std::mt19937_64& rng) {
  std::vector<size_t> letters;
  for (size_t i = 0; i < w->size(); ++i) {
    if (std::isalpha(static_cast<unsigned char>((*w)[i]))) letters.push_back(i);
  }
  if (letters.size() < 2) return false;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const size_t i = Pick(letters, rng);
    const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    const std::string before = *w;
    if (u < 0.4) {  // adjacent key
      const char lower = static_cast<char>(std::tolower(static_cast<unsigned char>((*w)[i])));
      const std::string_view nb = Neighbours(lower);
      if (nb.empty()) continue;
      char r = nb[Index(nb.size(), rng)];
      if (std::isupper(static_cast<unsigned char>((*w)[i]))) {
        r = static_cast<char>(std::toupper(static_cast<unsigned char>(r)));
      }
      (*w)[i] = r;
    } else if (u < 0.6) {  // dropped letter
      if (letters.size() < 3) continue;
      w->erase(i, 1);
    } else if (u < 0.8) {  // doubled letter
      w->insert(i, 1, (*w)[i]);
    } else {  // swapped neighbours
      if (i + 1 >= w->size() || !std::isalpha(static_cast<unsigned char>((*w)[i + 1]))) continue;
      std::swap((*w)[i], (*w)[i + 1]);
    }
    if (*w != before) return true;
  }
  return false;
}

std::vector<std::string> SplitWords(const std::string& s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && s[i] == ' ') ++i;
    size_t j = i;
    while (j < s.size() && s[j] != ' ') ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string JoinWords(const std::vector<std::string>& w) {
  std::string out;
  for (const std::string& s : w) out += (out.empty() ? "" : " ") + s;
  return out;
}

// ---------------------------------------------------------------- the writer

class Writer {
 public:
  Writer(const ReminderContext& ctx, const WritingStyle& style, Split split,
         std::mt19937_64& rng)
      : ctx_(ctx), style_(style), split_(split), rng_(rng) {}

  GeneratedReminder Write();

 private:
  struct Slot {
    std::string name;
    std::string value;  // itself a template
  };

  void Set(std::string name, std::string value) {
    for (Slot& s : slots_) {
      if (s.name == name) {
        s.value = std::move(value);
        return;
      }
    }
    slots_.push_back({std::move(name), std::move(value)});
  }
  std::string Expand(std::string_view t, int depth);
  std::string SlotValue(std::string_view name, int depth);
  std::string Describe(const Entity& target, const std::vector<const Entity*>& pool,
                       std::string_view noun_word, std::string* error);
  std::string Render(const Description& d, const Entity& target, std::string_view noun_word);
  std::string PositionPhrase(Direction d);
  std::string LandmarkName(const Entity& e);
  std::string Side(bool robot_left);  // "your left" / "my right" for a world side
  std::string RelationWords(Relation relation, const std::string& landmark);
  std::string WhereWords(const std::string& place_id, Relation relation,
                         const std::string& ref_slot);
  std::string DescribeAside(const Entity& target, const std::vector<const Entity*>& pool,
                            std::string_view noun_word);
  bool Fill(std::string* error);
  // The template's clauses expanded, filled, punctuated: one line of text.
  std::string Compose(std::string_view tmpl, bool urgent);
  // Words as typed: articles dropped by terse writers, casing.
  std::vector<std::string> Surface(const std::string& text);
  // One slip in the colour word the description used; false when there is none.
  bool MisspellColour(std::vector<std::string>* words);

  const ReminderContext& ctx_;
  const WritingStyle& style_;
  Split split_;
  std::mt19937_64& rng_;
  std::vector<Entity> all_;
  std::vector<Slot> slots_;
  Viewpoint view_ = Viewpoint::kRobot;
  bool question_ = false;  // the clause being expanded asks ("could you ...")
  bool polite_used_ = false;
  bool hedged_ = false;
  bool hard_noun_ = false;
  std::string focus_;
  std::string ref_family_;
  std::vector<AttributeKind> attributes_;
  std::string colour_said_;  // the colour word the description used, for a hard misspelling
  std::string noun_said_;    // the word for the object being handled
  std::string reference_;    // the first expansion of {ref} or {rel}
};

std::string Writer::Expand(std::string_view t, int depth) {
  std::string out;
  if (depth > kMaxDepth) return out;
  size_t i = 0;
  // Finds the index of the bracket closing the one at `open`.
  auto closing = [&](size_t open) {
    int level = 0;
    for (size_t j = open; j < t.size(); ++j) {
      if (t[j] == '[' || t[j] == '(' || t[j] == '{') ++level;
      if (t[j] == ']' || t[j] == ')' || t[j] == '}') {
        if (--level == 0) return j;
      }
    }
    return t.size();
  };
  while (i < t.size()) {
    const char c = t[i];
    if (c == '[') {
      const size_t end = closing(i);
      std::vector<std::string_view> options;
      int level = 0;
      size_t start = i + 1;
      for (size_t j = i + 1; j < end; ++j) {
        if (t[j] == '[' || t[j] == '(' || t[j] == '{') ++level;
        if (t[j] == ']' || t[j] == ')' || t[j] == '}') --level;
        if (t[j] == '|' && level == 0) {
          options.push_back(t.substr(start, j - start));
          start = j + 1;
        }
      }
      options.push_back(t.substr(start, end - start));
      out += Expand(Pick(options, rng_), depth + 1);
      i = end + 1;
    } else if (c == '(') {
      const size_t end = closing(i);
      if (Chance(style_.verbosity, rng_)) out += Expand(t.substr(i + 1, end - i - 1), depth + 1);
      i = end + 1;
    } else if (c == '{') {
      const size_t end = closing(i);
      out += SlotValue(t.substr(i + 1, end - i - 1), depth);
      i = end + 1;
    } else {
      out.push_back(c);
      ++i;
    }
  }
  return out;
}

std::string Writer::SlotValue(std::string_view name, int depth) {
  if (name == "P") {  // politeness before an imperative
    if (!Chance(style_.politeness, rng_)) return "";
    polite_used_ = true;
    const std::string_view p = Pick({"please ", "please ", "could you ", "can you ",
                                     "would you "}, rng_);
    if (p != "please ") question_ = true;
    return std::string(p);
  }
  if (name == "H") {  // hedge before a statement
    if (hedged_ || !Chance(style_.hedging, rng_)) return "";
    hedged_ = true;
    return std::string(Pick({"I think ", "I think ", "maybe ", "I guess ", "probably ",
                             "pretty sure "}, rng_));
  }
  for (const Slot& s : slots_) {
    if (s.name != name) continue;
    std::string value = Expand(s.value, depth + 1);
    if ((name == "ref" || name == "rel") && reference_.empty()) reference_ = value;
    return value;
  }
  return std::string(name);  // a template bug shows in the text, and tests catch it
}

std::string Writer::Side(bool robot_left) {
  const bool left = view_ == Viewpoint::kRobot ? robot_left : !robot_left;
  return std::string(view_ == Viewpoint::kRobot ? "your " : "my ") + (left ? "left" : "right");
}

// A relation to a landmark as the person says it, the landmark being the template `landmark`
// ("{lmn}"): "to the right of {lmn}, your right", "in front of {lmn}, closer to me".
std::string Writer::RelationWords(Relation relation, const std::string& landmark) {
  const bool train = split_ == Split::kTrain;
  const std::string& lm = landmark;
  switch (relation) {
    case Relation::kRightOf:
    case Relation::kLeftOf: {
      // Relations are the person's: right of the plate is +y, the robot's left.
      const bool robot_left = relation == Relation::kRightOf;
      const std::string vs = Side(robot_left);            // "your left"
      const std::string s = vs.substr(vs.find(' ') + 1);  // "left"
      return train ? "[on " + vs + " side of " + lm + "|to the " + s + " of " + lm + ", " + vs +
                         "|on the " + s + " side of " + lm + " - " + vs + "]"
                   : "[just to " + vs + " of " + lm + "|beside " + lm + " on " + vs + "|on " +
                         lm + "'s " + s + ", " + vs + "]";
    }
    case Relation::kInFrontOf:
      return train ? "[in front of " + lm + ", closer to me|on my side of " + lm + "]"
                   : "[between " + lm + " and me|nearer to me than " + lm + "]";
    case Relation::kBehind:
      return train ? "[behind " + lm + ", closer to you|on your side of " + lm + "]"
                   : "[between you and " + lm + "|nearer to you than " + lm + "]";
    case Relation::kFarFrom: return "[away from " + lm + "|further from " + lm + "]";
    case Relation::kInside: break;
  }
  return "[in|into] " + lm;
}

// Describes another object or place than the one the reminder is about (where the object goes,
// the one the robot wrongly took) without changing what the reminder records of its own
// description (attributes, reference family, the colour word a hard typo may hit). "" when the
// target cannot be told apart from its kind.
std::string Writer::DescribeAside(const Entity& target, const std::vector<const Entity*>& pool,
                                  std::string_view noun_word) {
  const std::vector<AttributeKind> attributes = attributes_;
  const std::string ref_family = ref_family_, colour = colour_said_;
  std::string ignored;
  std::string out = Describe(target, pool, noun_word, &ignored);
  attributes_ = attributes;
  ref_family_ = ref_family;
  colour_said_ = colour;
  return out;
}

// Where something goes, as a template: the place, described among its kind into the slot
// `ref_slot`, with the relation ("[in|into] {dref}", "to the left of {dref}, your left").
// "" when the place is not in the layout or cannot be described.
std::string Writer::WhereWords(const std::string& place_id, Relation relation,
                               const std::string& ref_slot) {
  const Entity* place = Find(all_, place_id);
  if (place == nullptr || place->noun.empty()) return "";
  std::vector<const Entity*> pool;
  for (const Entity& e : all_) {
    if (e.noun == place->noun) pool.push_back(&e);
  }
  const std::string ref = DescribeAside(*place, pool, NounWord(place->noun, false, rng_));
  if (ref.empty()) return "";
  Set(ref_slot, ref);
  return RelationWords(relation, "{" + ref_slot + "}");
}

std::string Writer::PositionPhrase(Direction d) {
  const bool train = split_ == Split::kTrain;
  switch (d) {
    case Direction::kLeft:
    case Direction::kRight: {
      const bool robot_left = (d == Direction::kLeft) == (view_ == Viewpoint::kRobot);
      const std::string side = Side(robot_left);
      return train ? std::string(Pick({"on ", "on ", "to ", "over to "}, rng_)) + side
                   : std::string(Pick({"over on ", "furthest to ", "way over on "}, rng_)) +
                         side;
    }
    case Direction::kNearMe:
      return train ? std::string(Pick({"closest to me", "in front of me"}, rng_))
                   : std::string(Pick({"nearest me", "nearest to me"}, rng_));
    case Direction::kFarFromMe:
      return train ? "furthest from me" : std::string(Pick({"farthest from me",
                                                            "farthest away from me"}, rng_));
    case Direction::kNearYou:
      return train ? "closest to you" : std::string(Pick({"nearest you", "nearest to you"},
                                                         rng_));
    case Direction::kFarFromYou:
      return train ? "furthest from you"
                   : std::string(Pick({"farthest from you", "farthest away from you"}, rng_));
  }
  return "";
}

std::string Writer::LandmarkName(const Entity& e) {
  return "the " + NounWord(e.noun, false, rng_);
}

std::string Writer::Render(const Description& d, const Entity& t, std::string_view noun_word) {
  static const std::array<std::string_view, 4> kOrd{"first", "second", "third", "fourth"};
  const bool train = split_ == Split::kTrain;
  const bool ordinal = d.rel == Description::Rel::kOrdinal;
  // The relational phrase after the noun.
  std::string rel;
  if (d.rel == Description::Rel::kPosition) {
    rel = PositionPhrase(d.direction);
    if (d.has_depth) {
      const std::string depth = PositionPhrase(d.depth);
      rel = train ? rel + " " + depth : depth + ", " + rel;  // "on your left closest to me"
    }
  }
  if (d.rel == Description::Rel::kLandmark) {
    rel = std::string(train ? Pick({"next to ", "next to ", "near "}, rng_)
                            : Pick({"by ", "beside ", "closest to "}, rng_)) +
          LandmarkName(*d.landmark);
  }
  std::string from_side;
  if (ordinal) {
    const bool robot_left = (d.direction == Direction::kLeft) == (view_ == Viewpoint::kRobot);
    from_side = Side(robot_left);
  }
  if (d.colour) colour_said_ = ColourWord(t.colour, rng_);
  // A shape that is a name ("mug", "tumbler") may become the head noun: "the blue mug".
  std::string head(noun_word);
  bool shape_done = false;
  if (d.shape) {
    const ShapeWords* sw = ShapeOf(t.shape);
    if (sw != nullptr && !sw->nouns.empty() && Chance(0.6, rng_)) {
      head = std::string(Pick(sw->nouns, rng_));
      shape_done = true;
    }
  }
  std::string out;
  if (train) {
    // Pre-modifiers: "the small broken blue reject cup ..."
    std::string pre;
    auto add = [&](const std::string& w) {
      if (!w.empty()) pre += (pre.empty() ? "" : " ") + w;
    };
    if (d.size) add(SizeWord(t.size, rng_));
    std::string with;
    if (d.shape && !shape_done) {
      with = ShapeWith(t.shape, rng_);
      if (with.empty() || ordinal || Chance(0.5, rng_)) {  // "the second broken gear from"
        add(ShapeAdjective(t.shape, rng_));
        with.clear();
      }
    }
    if (d.colour) add(colour_said_);
    if (d.kind) add(QualifierWord(t.qualifier, false, rng_));
    std::string post;
    if (!with.empty()) post = "with " + with;
    if (!rel.empty()) post += (post.empty() ? "" : " ") + rel;
    if (ordinal) {
      out = "the " + std::string(kOrd[static_cast<size_t>(d.ordinal - 1)]) + " " +
            (pre.empty() ? "" : pre + " ") + head + " from " + from_side;
    } else if (!pre.empty() && !rel.empty() && Chance(style_.reorder_rate, rng_)) {
      // Postposed attributes: "the cup on your left, the blue one".
      out = "the " + head + " " + post + ", the " + pre + " one";
    } else {
      // "the blue one", "the one next to the pitcher": the kind is clear from the scene.
      const bool one = !shape_done && (pre.empty() ? !rel.empty() && Chance(0.15, rng_)
                                                   : Chance(0.25, rng_));
      out = "the " + (pre.empty() ? "" : pre + " ") + (one ? "one" : head) +
            (post.empty() ? "" : " " + post);
    }
  } else {
    // Relative clauses: "the cup that's blue and small, over on your left".
    std::vector<std::string> props;
    std::string premod;
    if (d.size) {
      // A comparative when the target is the smallest or largest of its kind.
      if (d.size_extreme != 0 && Chance(0.7, rng_)) {
        const bool two = std::abs(d.size_extreme) == 1;
        premod = d.size_extreme < 0 ? (two ? "smaller" : "smallest")
                                    : std::string(two ? Pick({"bigger", "larger"}, rng_)
                                                      : Pick({"biggest", "largest"}, rng_));
      } else {
        props.push_back(SizeWord(t.size, rng_));
      }
    }
    if (d.colour) {
      const bool dark = t.colour.rfind("dark ", 0) == 0;
      if (dark && d.colour_darkest && Chance(0.4, rng_)) {
        premod += (premod.empty() ? "" : " ") + std::string("darker");  // "the darker gear"
        colour_said_.clear();
      } else if (Chance(0.3, rng_)) {
        premod += (premod.empty() ? "" : " ") + colour_said_ + " coloured";
      } else {
        props.push_back(colour_said_);
      }
    }
    std::string has;
    if (d.shape && !shape_done) {
      const std::string with = ShapeWith(t.shape, rng_);
      if (!with.empty() && Chance(0.6, rng_)) {
        has = with;
      } else {
        props.push_back(ShapeAdjective(t.shape, rng_));
      }
    }
    std::string for_what;
    if (d.kind) for_what = QualifierWord(t.qualifier, true, rng_);
    if (ordinal) {
      const std::string_view ord = kOrd[static_cast<size_t>(d.ordinal - 1)];
      out = Chance(0.5, rng_) ? "the " + std::string(ord) + " " +
                                    (premod.empty() ? "" : premod + " ") + head +
                                    ", counting from " + from_side
                              : head + " number " + std::to_string(d.ordinal) + " from " +
                                    from_side;
      if (!premod.empty() && out.rfind("the ", 0) != 0) out = premod + " " + out;
    } else {
      out = "the " + (premod.empty() ? "" : premod + " ") + head;
      if (!for_what.empty()) out += " for " + for_what;
      if (!rel.empty()) out += " " + rel;
    }
    std::string clause;
    if (!has.empty()) clause = std::string(Pick({"that has ", "which has "}, rng_)) + has;
    if (!props.empty()) {
      std::string list = props[0];
      for (size_t i = 1; i < props.size(); ++i) list += " and " + props[i];
      clause += (clause.empty() ? "" : " and ") +
                std::string(Pick({"that's ", "that is ", "which is "}, rng_)) + list;
    }
    if (!clause.empty()) out += (ordinal || !rel.empty() ? ", " : " ") + clause;
  }
  return out;
}

std::string Writer::Describe(const Entity& target, const std::vector<const Entity*>& pool,
                             std::string_view noun_word, std::string* error) {
  if (pool.size() == 1) {  // the only one of its kind: its name is enough
    attributes_.clear();
    ref_family_.clear();
    return "the " + std::string(noun_word);
  }
  const std::vector<Description> cands = Candidates(target, pool, all_, style_, view_);
  if (cands.empty()) {
    *error = "layout: object '" + target.id + "' cannot be told apart from the other " +
             target.noun + "s by colour, shape, size, kind or position";
    return "";
  }
  // People name with as little as they need; some over-specify.
  const double overspecify = 0.1 + 0.3 * style_.verbosity;
  const bool any_single = std::any_of(cands.begin(), cands.end(),
                                      [](const Description& d) { return AttributeCount(d) == 1; });
  const bool want_pair = !any_single || Chance(overspecify, rng_);
  std::vector<double> w;
  for (const Description& d : cands) {
    const bool pair = AttributeCount(d) == 2;
    w.push_back(pair == want_pair ? d.weight : 0.0);
  }
  std::discrete_distribution<size_t> pick(w.begin(), w.end());
  const Description& d = cands[pick(rng_)];
  // Record the attributes, the first-named one giving the family.
  attributes_.clear();
  if (d.kind) attributes_.push_back(AttributeKind::kKind);
  if (d.colour) attributes_.push_back(AttributeKind::kColour);
  if (d.shape) attributes_.push_back(AttributeKind::kShape);
  if (d.size) attributes_.push_back(AttributeKind::kSize);
  if (d.rel == Description::Rel::kPosition) attributes_.push_back(AttributeKind::kPosition);
  if (d.rel == Description::Rel::kOrdinal) attributes_.push_back(AttributeKind::kOrdinal);
  if (d.rel == Description::Rel::kLandmark) attributes_.push_back(AttributeKind::kLandmark);
  if (d.rel != Description::Rel::kNone && attributes_.size() == 2) {
    std::swap(attributes_[0], attributes_[1]);  // the relation is the primary cue of a pair
  }
  ref_family_ = std::string(RefFamilyName(attributes_.front(), split_));
  return Render(d, target, noun_word);
}

// Fills the slots for the mistake; false with *error on bad input.
bool Writer::Fill(std::string* error) {
  const sim::Layout& layout = ctx_.layout;
  const sim::TaskTruth& truth = layout.truth;
  const bool kitchen = layout.scenario == Scenario::kKitchen;
  const std::string& object_id =
      ctx_.mistake == Mistake::kWrongRegion || ctx_.plan.target_object.empty()
          ? truth.target_object
          : ctx_.plan.target_object;
  const Entity* object = Find(all_, object_id);
  if (object == nullptr) {
    *error = (object_id == truth.target_object ? "layout.truth.target_object '"
                                               : "plan.target_object '") +
             object_id + "' is not among layout.objects";
    return false;
  }
  if (object->noun.empty()) {
    *error = "layout.objects['" + object->id + "'].category is empty";
    return false;
  }
  // The wrong-region reminder talks about two objects of one kind: the category's word for
  // both, the shape's own name ("mug") only inside the description of the meant one.
  const std::string n = ctx_.mistake == Mistake::kWrongRegion
                            ? NounWord(object->noun, hard_noun_, rng_)
                            : ObjectWord(object->noun, object->shape, hard_noun_, rng_);
  noun_said_ = n;
  Set("n", n);
  Set("it", "[it|it|the " + n + "]");
  // People also name the object the robot handles by its looks or place ("don't push the dark
  // grey gear in the back row"), not only the one it should take: a description is no retarget.
  if (ctx_.mistake != Mistake::kWrongRegion) {
    std::vector<const Entity*> kind;
    for (const Entity& e : all_) {
      if (e.noun == object->noun) kind.push_back(&e);
    }
    const std::string self = kind.size() > 1 ? DescribeAside(*object, kind, n) : "";
    if (!self.empty()) {
      Set("self", self);
      Set("it", "[it|it|the " + n + "|{self}|{self}]");
    }
  }
  focus_ = object->id;
  const bool cup = object->noun == "cup";
  // Where the object goes: people add it to what is wrong and how to fix it ("don't push it,
  // pick it up and put it in the red bin"), and it is no placement change.
  const std::string dest = WhereWords(truth.target_place, truth.relation, "dref");
  Set("dest", dest.empty() ? "[where it goes|where it belongs]" : dest);

  switch (ctx_.mistake) {
    case Mistake::kWrongAction: {
      if (truth.action == ActionKind::kGrasp) {
        Set("do", "[pick {it} up|pick up the {n}|grab {it}|lift {it}|take {it}|grasp {it}]");
        Set("dont", "[don't push {it}|stop pushing {it}|don't shove {it}|no pushing]");
        Set("bad", "you're [pushing|shoving|sweeping] {it}");
        Set("figure", "[you're not a broom|you're not a bulldozer|this isn't hockey|don't "
                      "bulldoze {it}|no sweeping|don't nudge {it} along]");
      } else {
        Set("do", "[push {it}|slide {it}|nudge {it}]");
        Set("dont", "[don't pick {it} up|no need to lift {it}]");
        Set("bad", "you're [picking|lifting] {it} up");
        Set("figure", "[no need to lift {it}|keep {it} on the table|it can stay on the table]");
      }
      Set("conseq", kitchen ? "[you'll knock {it} over|it's going to spill|the water will "
                              "spill|it'll tip over]"
                            : "[it'll fall off the table|you'll knock {it} off the table]");
      return true;
    }
    case Mistake::kWrongRegion: {
      std::vector<const Entity*> pool;
      for (const Entity& e : all_) {
        if (e.noun == object->noun) pool.push_back(&e);
      }
      const std::string ref = Describe(*object, pool, n, error);
      if (ref.empty()) return false;
      Set("ref", ref);
      Set("do", "[grab|take|get|go for|pick up|use] {ref}");
      // The one the robot went for, named to say it is not that one.
      const Entity* wrong = Find(all_, ctx_.plan.target_object);
      const std::string wrong_ref =
          wrong != nullptr && wrong != object ? DescribeAside(*wrong, pool, n) : "";
      Set("wrongref", wrong_ref.empty() ? "[that one|that {n}|the one you're going for]"
                                        : wrong_ref);
      return true;
    }
    case Mistake::kWrongPose: {
      std::string fix;
      switch (truth.grasp) {
        case GraspPose::kSide:
          fix = cup ? (HasHandle(object->shape) ? "[by the handle|by the handle|from the side]"
                                                : "[from the side|by the side|around the "
                                                  "middle|from the side]")
                    : "[from the side|by the side|by its rim]";
          break;
        case GraspPose::kTop:
          fix = cup ? "[from the top|from above]"
                    : "[from the top|from above|flat from above|by the middle|by the hub]";
          break;
        case GraspPose::kTilted: fix = "[at an angle|tilted]"; break;
      }
      std::string bad;
      switch (ctx_.plan.grasp) {
        case GraspPose::kSide:
          bad = cup ? "[from the side|by the side]" : "[by its teeth|by the teeth|by the edge]";
          break;
        case GraspPose::kTop: bad = cup ? "[from the top|by the rim]" : "[from the top]"; break;
        case GraspPose::kTilted:
          bad = cup ? "[at an angle|tilted|crooked]" : "[sideways|at an angle|crooked]";
          break;
      }
      Set("fix", fix);
      Set("badgrip", bad);
      Set("hold", "[hold|grab|grip|take] {it} {fix}");
      Set("conseq", cup ? "[it'll tip|it's going to tip over|you'll spill the water|it'll "
                          "spill]"
                        : "[it'll slip|it's going to slip|you'll drop {it}|it'll fall]");
      return true;
    }
    case Mistake::kWrongSpatialRelation: {
      const Entity* place = Find(all_, truth.target_place);
      if (place == nullptr) {
        *error = "layout.truth.target_place '" + truth.target_place +
                 "' is not among layout.places or layout.objects";
        return false;
      }
      if (place->noun.empty()) {
        *error = "layout.places['" + place->id + "'].kind is empty";
        return false;
      }
      focus_ = place->id;
      // Where the robot is taking it now, named to say it is not there.
      const std::string wrong_dest =
          WhereWords(ctx_.plan.target_place, ctx_.plan.relation, "wdref");
      Set("wrongdest", wrong_dest.empty() ? "[there|over there]" : wrong_dest);
      std::vector<const Entity*> pool;
      for (const Entity& e : all_) {
        if (e.noun == place->noun) pool.push_back(&e);
      }
      const std::string bn = NounWord(place->noun, false, rng_);
      Set("bn", bn);
      const bool same_place = ctx_.plan.target_place == truth.target_place;
      // The place itself: "the plate" when it is the only one, else described.
      const std::string place_ref = Describe(*place, pool, bn, error);
      if (place_ref.empty()) return false;
      Set("ref", place_ref);
      Set("lmn", place_ref);
      if (truth.relation == Relation::kInside || !kitchen) {
        Set("rel", "[in|into] {ref}");
        Set("put", "[put|drop|throw|toss] {it} [in|into] {ref}");
        Set("wrongplace", same_place ? "[in the {bn}, not next to it|not next to the {bn}]"
                                     : "[wrong {bn}|not that {bn}|that's the wrong {bn}|not "
                                       "that one]");
        return true;
      }
      Set("rel", RelationWords(truth.relation, "{lmn}"));
      Set("put", "[put|set|place] {it} (down) {rel}");
      const bool opposite =
          same_place && ((ctx_.plan.relation == Relation::kLeftOf &&
                          truth.relation == Relation::kRightOf) ||
                         (ctx_.plan.relation == Relation::kRightOf &&
                          truth.relation == Relation::kLeftOf) ||
                         (ctx_.plan.relation == Relation::kInFrontOf &&
                          truth.relation == Relation::kBehind) ||
                         (ctx_.plan.relation == Relation::kBehind &&
                          truth.relation == Relation::kInFrontOf));
      if (opposite) {
        Set("wrongplace", "[wrong side|other side of {lmn}|not on that side|that's the wrong "
                          "side]");
      } else if (same_place && ctx_.plan.relation == Relation::kFarFrom) {
        Set("wrongplace", "[too far|that's too far from me|not over there|too far away]");
      } else {
        Set("wrongplace", "[not there|wrong spot|that's the wrong spot]");
      }
      return true;
    }
    case Mistake::kNone: break;
  }
  *error = "mistake: none (a reminder needs a mistake)";
  return false;
}

// Lower-case letters of `w` only: "Blue!" -> "blue".
std::string Letters(std::string_view w) {
  std::string out;
  for (char ch : w) {
    if (std::isalpha(static_cast<unsigned char>(ch))) {
      out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
    }
  }
  return out;
}

bool EndsSentence(char c) { return c == '.' || c == '!' || c == '?'; }

std::string Writer::Compose(std::string_view tmpl, bool urgent) {
  // Split into clauses at '~'; some writers reorder them.
  std::vector<std::string_view> clauses;
  size_t start = 0;
  for (size_t j = 0; j <= tmpl.size(); ++j) {
    if (j == tmpl.size() || tmpl[j] == '~') {
      clauses.push_back(tmpl.substr(start, j - start));
      start = j + 1;
    }
  }
  if (clauses.size() > 1 && Chance(style_.reorder_rate, rng_)) {
    std::shuffle(clauses.begin(), clauses.end(), rng_);
  }
  // Expand each clause, a filler at its start now and then, joined with this writer's
  // punctuation.
  std::string text;
  for (std::string_view clause_template : clauses) {
    question_ = false;
    std::string clause = Expand(clause_template, 0);
    while (!clause.empty() && clause.front() == ' ') clause.erase(clause.begin());
    while (!clause.empty() && clause.back() == ' ') clause.pop_back();
    if (clause.empty()) continue;
    if (Chance(style_.filler_rate, rng_)) {
      clause = std::string(Pick({"um ", "uh ", "uhh ", "hmm ", "oh ", "er ", "no no ", "like "},
                                rng_)) +
               clause;
    }
    if (question_ && !EndsSentence(clause.back()) && clause.back() != ',') clause += "?";
    if (!text.empty()) {
      if (EndsSentence(text.back()) || text.back() == ',') {
        text += " ";
      } else {
        text += urgent ? std::string(Pick({"! ", ", ", " - ", "!! "}, rng_))
                       : std::string(Pick({", ", ". ", " - ", "... ", " ", ", "}, rng_));
      }
    }
    text += clause;
  }
  if (text.empty()) return text;
  if (!polite_used_ && Chance(style_.politeness * 0.3, rng_)) {
    if (EndsSentence(text.back())) text.pop_back();
    text += ", please";
  }
  // An urgent opening, sometimes one that fits the mistake.
  if (urgent) {
    std::string_view opener;
    switch (ctx_.mistake) {
      case Mistake::kWrongRegion:
        opener = Pick({"stop! ", "wait! ", "STOP! ", "hey, ", "no no no, ", "wait, "}, rng_);
        break;
      case Mistake::kWrongPose:
        opener = Pick({"stop! ", "wait! ", "careful! ", "whoa, ", "STOP ", "hold on, "}, rng_);
        break;
      default: opener = Pick({"stop! ", "wait! ", "STOP! ", "hey! ", "wait, ", "hold on! "}, rng_);
    }
    text = std::string(opener) + text;
  }
  if (!EndsSentence(text.back()) && text.back() != ',') {
    text += urgent ? std::string(Pick({"!", "!", "!!", ""}, rng_))
                   : std::string(Pick({".", "", ".", "!"}, rng_));
  }
  return text;
}

std::vector<std::string> Writer::Surface(const std::string& text) {
  std::vector<std::string> words = SplitWords(text);
  // Telegraphic writers drop articles.
  if (Chance(style_.terse, rng_)) {
    std::vector<std::string> kept;
    for (const std::string& w : words) {
      if (w == "the" && Chance(0.6, rng_)) continue;
      kept.push_back(w);
    }
    if (!kept.empty()) words = std::move(kept);
  }
  // Casing: all lower case (a shout may stay), or sentence case with a capital I.
  const bool lower = Chance(style_.lowercase, rng_);
  bool sentence_start = true;
  for (std::string& w : words) {
    const bool shout = w.size() > 1 && w != "I'm" && std::all_of(w.begin(), w.end(), [](char ch) {
                         return !std::isalpha(static_cast<unsigned char>(ch)) ||
                                std::isupper(static_cast<unsigned char>(ch));
                       });
    if (lower) {
      if (!shout || Chance(0.5, rng_)) {
        for (char& ch : w) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      }
    } else {
      if (w == "i") w = "I";
      if (sentence_start) w[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(w[0])));
    }
    sentence_start = EndsSentence(w.back());
  }
  return words;
}

bool Writer::MisspellColour(std::vector<std::string>* words) {
  if (colour_said_.empty()) return false;
  // "grey" of "dark grey"
  const std::string key = colour_said_.substr(colour_said_.rfind(' ') + 1);
  for (std::string& w : *words) {
    std::string core = w;  // the word without trailing punctuation
    while (!core.empty() && !std::isalpha(static_cast<unsigned char>(core.back()))) core.pop_back();
    if (core.size() < 3 || Letters(core) != key) continue;
    std::string slipped = core;
    if (Slip(&slipped, rng_)) {
      w = slipped + w.substr(core.size());
      return true;
    }
  }
  return false;
}

GeneratedReminder Writer::Write() {
  GeneratedReminder out;
  all_ = BuildEntities(ctx_.layout);
  view_ = style_.viewpoint;
  if (Chance(style_.viewpoint_switch, rng_)) {
    view_ = view_ == Viewpoint::kRobot ? Viewpoint::kPerson : Viewpoint::kRobot;
  }
  // A deliberately hard reminder: a rare synonym, or (after typing) a misspelled colour.
  const bool hard = Chance(style_.hard_rate, rng_);
  const Entity* obj = Find(all_, ctx_.plan.target_object.empty() ? ctx_.layout.truth.target_object
                                                                 : ctx_.plan.target_object);
  hard_noun_ = hard && obj != nullptr && HasRareNoun(obj->noun) && Chance(0.5, rng_);
  if (!Fill(&out.error)) return out;

  // The sentence frame: one of the split's families for this scenario and mistake.
  const bool kitchen = ctx_.layout.scenario == Scenario::kKitchen;
  std::vector<const Family*> frames;
  for (const Family& f : Frames()) {
    if (f.split == split_ && f.mistake == ctx_.mistake && (kitchen ? f.kitchen : f.factory)) {
      frames.push_back(&f);
    }
  }
  if (frames.empty()) {
    out.error = "mistake: no sentence frame for this scenario and mistake";
    return out;
  }
  const Family& family = *Pick(frames, rng_);
  const bool urgent = Chance(style_.urgency, rng_);
  const std::string text = Compose(Pick(family.templates, rng_), urgent);
  if (text.empty()) {
    out.error = "template: family " + std::string(family.name) + " expanded to nothing";
    return out;
  }
  std::vector<std::string> words = Surface(text);
  out.clean_text = JoinWords(words);
  out.words = static_cast<int>(words.size());

  // Typing slips, a few per cent of words.
  for (std::string& w : words) {
    if (Chance(style_.typo_rate, rng_) && Slip(&w, rng_)) ++out.typos;
  }
  // Hard: the rare noun if it made it into the words, else a misspelled colour.
  bool hard_done = hard_noun_ && std::any_of(words.begin(), words.end(), [&](const std::string& w) {
                     return Letters(w) == noun_said_;
                   });
  if (hard && !hard_done) hard_done = MisspellColour(&words);
  out.hard = hard_done;
  out.text = JoinWords(words);
  out.family = std::string(family.name);
  out.ref_family = ref_family_;
  out.attributes = attributes_;
  out.focus = focus_;
  out.reference = reference_;
  return out;
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace

std::string_view Name(AttributeKind kind) {
  static const std::array<std::string_view, kNumAttributeKinds> k{
      "colour", "shape", "size", "position", "ordinal", "landmark", "kind"};
  const auto i = static_cast<size_t>(kind);
  return i < k.size() ? k[i] : std::string_view("invalid");
}

WritingStyle WritingStyle::FromSeed(uint64_t seed) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 0x5EED5EEDULL);
  WritingStyle s;
  s.politeness = Uniform(rng, 0.0, 0.7);
  s.urgency = Uniform(rng, 0.1, 0.8);
  s.verbosity = Uniform(rng, 0.2, 0.9);
  s.hedging = Uniform(rng, 0.0, 0.35);
  s.filler_rate = Uniform(rng, 0.0, 0.25);
  const double u = Uniform(rng, 0.0, 1.0);
  s.typo_rate = 0.06 * u * u;  // most people type cleanly, a few are sloppy; mean 2 %
  s.reorder_rate = Uniform(rng, 0.0, 0.5);
  s.hard_rate = Uniform(rng, 0.02, 0.1);
  s.lowercase = Uniform(rng, 0.0, 1.0) < 0.5 ? 0.9 : 0.1;
  s.terse = Uniform(rng, 0.0, 0.4);
  s.prefer_colour = Uniform(rng, 0.2, 1.5);
  s.prefer_shape = Uniform(rng, 0.2, 1.5);
  s.prefer_size = Uniform(rng, 0.1, 1.0);
  s.prefer_position = Uniform(rng, 0.2, 1.5);
  s.prefer_ordinal = Uniform(rng, 0.1, 1.0);
  s.prefer_landmark = Uniform(rng, 0.1, 1.0);
  s.viewpoint = Uniform(rng, 0.0, 1.0) < 0.65 ? Viewpoint::kRobot : Viewpoint::kPerson;
  s.viewpoint_switch = Uniform(rng, 0.0, 0.15);
  return s;
}

GeneratedReminder GenerateReminder(const ReminderContext& context, const WritingStyle& style,
                                   Split split, std::mt19937_64& rng) {
  return Writer(context, style, split, rng).Write();
}

std::vector<FamilyInfo> AllFamilies() {
  std::vector<FamilyInfo> out;
  for (const Family& f : Frames()) {
    FamilyInfo i;
    i.name = std::string(f.name);
    i.split = f.split;
    i.kitchen = f.kitchen;
    i.factory = f.factory;
    i.mistake = f.mistake;
    out.push_back(std::move(i));
  }
  for (const RefFamily& f : RefFamilies()) {
    FamilyInfo i;
    i.name = std::string(f.name);
    i.split = f.split;
    i.kitchen = i.factory = true;
    i.attribute = f.kind;
    i.is_reference = true;
    out.push_back(std::move(i));
  }
  return out;
}

std::vector<std::string> Families(Split split) {
  std::vector<std::string> out;
  for (const FamilyInfo& f : AllFamilies()) {
    if (f.split == split) out.push_back(f.name);
  }
  return out;
}

Split SplitOfFamily(std::string_view name, bool* known) {
  for (const FamilyInfo& f : AllFamilies()) {
    if (f.name == name) {
      if (known) *known = true;
      return f.split;
    }
  }
  if (known) *known = false;
  return Split::kTrain;
}

}  // namespace h2r::participant
