#include "sim/catalog.h"

namespace h2r::sim {

const std::vector<ObjectVariant>& CupVariants() {
  static const std::vector<ObjectVariant> kCups = {
      {"cup_mug", "cup", "mug", "medium", 0.040, 0.095, 0.25, true, 0, 0, 0},
      {"cup_tumbler", "cup", "tumbler", "medium", 0.034, 0.120, 0.22, false, 0, 0, 0},
      {"cup_small", "cup", "cup", "small", 0.032, 0.080, 0.18, false, 0, 0, 0},
      {"cup_large_mug", "cup", "mug", "large", 0.045, 0.105, 0.30, true, 0, 0, 0},
  };
  return kCups;
}

const std::vector<ObjectVariant>& KitchenExtras() {
  static const std::vector<ObjectVariant> kExtras = {
      {"bottle", "bottle", "bottle", "large", 0.035, 0.220, 0.50, false, 0, 0, 0},
      {"pitcher", "pitcher", "pitcher", "large", 0.060, 0.180, 0.80, true, 0, 0, 0},
  };
  return kExtras;
}

const std::vector<ObjectVariant>& GearVariants() {
  static const std::vector<ObjectVariant> kGears = {
      {"gear_small", "gear", "gear", "small", 0.032, 0.022, 0.10, false, 14, 0, 0.005},
      {"gear_medium", "gear", "gear", "medium", 0.038, 0.022, 0.12, false, 16, 0, 0.005},
      {"gear_large", "gear", "gear", "large", 0.043, 0.022, 0.15, false, 18, 0, 0.005},
  };
  return kGears;
}

ObjectVariant ChippedGear(const ObjectVariant& good) {
  static const std::vector<ObjectVariant> kChipped = [] {
    std::vector<ObjectVariant> v;
    for (const ObjectVariant& g : GearVariants()) {
      ObjectVariant c = g;
      c.shape = "chipped gear";
      c.missing_teeth = 4;
      if (g.name == "gear_small") c.name = "gear_small_chipped";
      if (g.name == "gear_medium") c.name = "gear_medium_chipped";
      if (g.name == "gear_large") c.name = "gear_large_chipped";
      v.push_back(c);
    }
    return v;
  }();
  for (const ObjectVariant& c : kChipped) {
    if (c.radius == good.radius) return c;
  }
  return kChipped.front();
}

const ObjectVariant* FindVariant(std::string_view name) {
  for (const auto* list : {&CupVariants(), &KitchenExtras(), &GearVariants()}) {
    for (const ObjectVariant& v : *list) {
      if (v.name == name) return &v;
    }
  }
  static const std::vector<ObjectVariant> kChipped = {ChippedGear(GearVariants()[0]),
                                                      ChippedGear(GearVariants()[1]),
                                                      ChippedGear(GearVariants()[2])};
  for (const ObjectVariant& v : kChipped) {
    if (v.name == name) return &v;
  }
  return nullptr;
}

const std::vector<NamedColor>& CupColors() {
  static const std::vector<NamedColor> kColors = {
      {"red", 0.80f, 0.12f, 0.10f},   {"blue", 0.12f, 0.25f, 0.80f},
      {"green", 0.15f, 0.62f, 0.20f}, {"yellow", 0.92f, 0.80f, 0.12f},
      {"white", 0.92f, 0.92f, 0.90f}, {"orange", 0.95f, 0.50f, 0.10f},
      {"purple", 0.50f, 0.20f, 0.65f},
  };
  return kColors;
}

}  // namespace h2r::sim
