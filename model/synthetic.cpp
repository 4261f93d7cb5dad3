#include "model/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>

namespace h2r::model {
namespace {

struct Colour {
  const char* name;
  uint8_t r, g, b;
};
constexpr std::array<Colour, 6> kColours = {{{"red", 210, 40, 35},
                                             {"green", 40, 170, 60},
                                             {"blue", 40, 70, 210},
                                             {"yellow", 230, 210, 40},
                                             {"purple", 140, 50, 170},
                                             {"white", 240, 240, 240}}};
enum class Shape { kCircle, kSquare, kTriangle };
constexpr std::array<const char*, 3> kNouns = {"cup", "box", "cone"};

struct Object {
  int colour = 0;
  Shape shape = Shape::kCircle;
  int cx = 0, cy = 0, radius = 5;
};

double Uniform(std::mt19937_64& rng) { return double(rng() >> 11) * (1.0 / 9007199254740992.0); }
int Below(std::mt19937_64& rng, int n) { return static_cast<int>(rng() % uint64_t(n)); }

bool Inside(const Object& o, int x, int y) {
  const int dx = x - o.cx, dy = y - o.cy;
  switch (o.shape) {
    case Shape::kCircle: return dx * dx + dy * dy <= o.radius * o.radius;
    case Shape::kSquare: return std::abs(dx) <= o.radius - 1 && std::abs(dy) <= o.radius - 1;
    case Shape::kTriangle:  // apex up
      return dy >= -o.radius && dy <= o.radius &&
             std::abs(dx) * 2 * o.radius <= (dy + o.radius) * o.radius;
  }
  return false;
}

// A reminder template: text with "{d}" for the object description, its family, and labels.
struct Template {
  Mistake mistake;
  CorrectionKind kind;
  int argument;  // argument class (see network.h)
  const char* family;
  const char* text;
};

// Families ending in "-h" are held out for the test split.
const std::vector<Template>& Templates() {
  using M = Mistake;
  using K = CorrectionKind;
  static const std::vector<Template> k = {
      {M::kWrongRegion, K::kRetarget, 0, "region-a", "no, the {d}"},
      {M::kWrongRegion, K::kRetarget, 0, "region-b", "not that one, take the {d}"},
      {M::kWrongRegion, K::kRetarget, 0, "region-c", "you should pick the {d} instead"},
      {M::kWrongRegion, K::kRetarget, 0, "region-h", "wrong one, i meant the {d}"},
      {M::kWrongAction, K::kChangeAction, 1, "action-a", "don't push the {d}, grasp it"},
      {M::kWrongAction, K::kChangeAction, 1, "action-b", "you should pick up the {d}, not push it"},
      {M::kWrongAction, K::kChangeAction, 2, "action-c", "just push the {d}, don't grasp it"},
      {M::kWrongAction, K::kChangeAction, 1, "action-h", "stop pushing the {d} and grasp it"},
      {M::kWrongPose, K::kChangeGrasp, 4, "pose-a", "grasp the {d} from the top"},
      {M::kWrongPose, K::kChangeGrasp, 3, "pose-b", "hold the {d} from the side"},
      {M::kWrongPose, K::kChangeGrasp, 5, "pose-c", "tilt your hand to grasp the {d}"},
      {M::kWrongPose, K::kChangeGrasp, 4, "pose-h", "you're holding the {d} wrong, take it from the top"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 7, "place-a", "put it to the left of the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 6, "place-b", "place it on the right of the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 9, "place-c", "it should go behind the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 8, "place-d", "put it in front of the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 10, "place-e", "put it inside the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 11, "place-f", "keep it far from the {d}"},
      {M::kWrongSpatialRelation, K::kChangePlacement, 7, "place-h", "it belongs on the left of the {d}"},
  };
  return k;
}

std::string Replace(std::string text, const std::string& description) {
  const size_t at = text.find("{d}");
  return text.replace(at, 3, description);
}

}  // namespace

std::vector<Sample> GenerateSynthetic(const SyntheticOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::vector<Sample> out;
  out.reserve(static_cast<size_t>(o.count));
  const int base_radius = std::max(3, std::min(o.width, o.height) / 11);
  for (int n = 0; n < o.count; ++n) {
    Sample s;
    s.id = "syn-" + std::to_string(o.seed) + "-" + std::to_string(n);
    s.scenario = n % 2 == 0 ? Scenario::kKitchen : Scenario::kFactory;
    s.width = o.width;
    s.height = o.height;
    s.grid_cols = o.grid_cols;
    s.grid_rows = o.grid_rows;
    // Objects: non-overlapping, mostly distinct colours; sometimes a same-coloured twin so
    // that a position word is needed.
    const int count = o.min_objects + Below(rng, o.max_objects - o.min_objects + 1);
    std::vector<Object> objects;
    std::vector<int> colours(kColours.size());
    for (size_t i = 0; i < colours.size(); ++i) colours[i] = static_cast<int>(i);
    std::shuffle(colours.begin(), colours.end(), rng);
    const bool twin = Uniform(rng) < 0.35;
    for (int tries = 0; static_cast<int>(objects.size()) < count && tries < 500; ++tries) {
      Object ob;
      ob.radius = base_radius + Below(rng, 2);
      ob.cx = ob.radius + 1 + Below(rng, o.width - 2 * ob.radius - 2);
      ob.cy = o.height / 4 + Below(rng, std::max(1, o.height * 3 / 4 - ob.radius - 1));
      ob.shape = static_cast<Shape>(Below(rng, 3));
      ob.colour = (twin && objects.size() == 1) ? objects[0].colour
                                                : colours[objects.size() % colours.size()];
      bool clear = true;
      for (const auto& other : objects) {
        const int dx = ob.cx - other.cx, dy = ob.cy - other.cy;
        if (dx * dx + dy * dy < (ob.radius + other.radius + 3) * (ob.radius + other.radius + 3)) {
          clear = false;
        }
      }
      if (clear) objects.push_back(ob);
    }
    // The object the reminder is about, and a description that names it uniquely.
    const int target = Below(rng, static_cast<int>(objects.size()));
    const Object& t = objects[static_cast<size_t>(target)];
    std::vector<int> same;
    for (size_t i = 0; i < objects.size(); ++i) {
      if (objects[i].colour == t.colour) same.push_back(static_cast<int>(i));
    }
    std::string desc = kColours[static_cast<size_t>(t.colour)].name;
    const bool noun = Uniform(rng) < 0.6;
    desc += noun ? std::string(" ") + kNouns[static_cast<size_t>(t.shape)] : " one";
    if (same.size() > 1) {
      bool leftmost = true;
      for (int i : same) leftmost = leftmost && objects[static_cast<size_t>(i)].cx >= t.cx;
      desc += leftmost ? " on the left" : " on the right";
    }
    // Reminder template.
    std::vector<const Template*> pool;
    for (const auto& tp : Templates()) pool.push_back(&tp);
    const Template& tp = *pool[static_cast<size_t>(Below(rng, static_cast<int>(pool.size())))];
    s.text = Replace(tp.text, desc);
    if (Uniform(rng) < 0.3) s.text[0] = static_cast<char>(std::toupper(s.text[0]));
    if (Uniform(rng) < 0.3) s.text += "!";
    s.mistake = tp.mistake;
    s.correction.kind = tp.kind;
    if (tp.argument >= 1 && tp.argument <= 2) s.correction.action = ActionKind(tp.argument - 1);
    if (tp.argument >= 3 && tp.argument <= 5) s.correction.grasp = GraspPose(tp.argument - 3);
    if (tp.argument >= 6) s.correction.relation = Relation(tp.argument - 6);
    const std::string object_id = std::string(kNouns[static_cast<size_t>(t.shape)]) + "_" +
                                  std::to_string(target);
    if (tp.kind == CorrectionKind::kChangePlacement) {
      s.correction.target_place = object_id;
    } else {
      s.correction.target_object = object_id;
    }
    s.family = tp.family;
    const bool held_out = o.hold_out_families && s.family.back() == 'h';
    s.split = held_out ? "test" : (n % 10 == 9 ? "val" : "train");
    // Render: table-like background with grain, a darker back wall, then the shapes.
    s.rgb.resize(static_cast<size_t>(o.width) * o.height * 3);
    const int wall = o.height / 5;
    std::vector<int> coverage(static_cast<size_t>(o.grid_cols) * o.grid_rows, 0);
    for (int y = 0; y < o.height; ++y) {
      for (int x = 0; x < o.width; ++x) {
        uint8_t* p = &s.rgb[(static_cast<size_t>(y) * o.width + x) * 3];
        const int grain = Below(rng, 17) - 8;
        if (y < wall) {
          p[0] = static_cast<uint8_t>(90 + grain);
          p[1] = static_cast<uint8_t>(95 + grain);
          p[2] = static_cast<uint8_t>(105 + grain);
        } else {
          p[0] = static_cast<uint8_t>(150 + grain + ((x / 7) % 2) * 6);
          p[1] = static_cast<uint8_t>(110 + grain);
          p[2] = static_cast<uint8_t>(70 + grain);
        }
        for (size_t i = 0; i < objects.size(); ++i) {
          if (!Inside(objects[i], x, y)) continue;
          const Colour& c = kColours[static_cast<size_t>(objects[i].colour)];
          const int shade = Below(rng, 11) - 5;
          p[0] = static_cast<uint8_t>(std::clamp(c.r + shade, 0, 255));
          p[1] = static_cast<uint8_t>(std::clamp(c.g + shade, 0, 255));
          p[2] = static_cast<uint8_t>(std::clamp(c.b + shade, 0, 255));
          if (static_cast<int>(i) == target) {
            ++coverage[static_cast<size_t>((y * o.grid_rows / o.height) * o.grid_cols +
                                           x * o.grid_cols / o.width)];
          }
        }
      }
    }
    // Focus: cells holding at least 15% of the target's pixels.
    int total = 0;
    for (int c : coverage) total += c;
    for (size_t c = 0; c < coverage.size(); ++c) {
      if (coverage[c] * 100 >= total * 15) s.focus_cells.push_back(static_cast<uint32_t>(c));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace h2r::model
