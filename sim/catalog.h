// One catalog of every shape in the worlds: the ODE world builder and the mesh generator
// (sim/assets/make_meshes.cpp) both read these numbers, so what is drawn is what collides.
// Units: metres, kilograms. Frames: z up; a shape's local origin is its centre of mass.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace h2r::sim {

// Primitive used for collision (and the base of the drawn mesh).
enum class ShapeKind { kBox, kCylinder, kCapsule, kSphere };

// A cup, bottle, pitcher or gear variant: a collision cylinder (axis along local z) plus
// the drawing details the generator adds (handle, teeth).
struct ObjectVariant {
  std::string_view name;      // mesh base name: meshes/<name>.obj
  std::string_view category;  // "cup", "bottle", "pitcher", "gear"
  std::string_view shape;     // perceived shape word: "mug", "tumbler", "bottle", "gear", ...
  std::string_view size;      // perceived size word: "small", "medium", "large"
  double radius = 0.04;
  double height = 0.10;
  double mass = 0.25;
  bool handle = false;        // mug handle (drawn only; outside the collision cylinder)
  int teeth = 0;              // gear teeth (drawn only; tips at radius + tooth_depth)
  int missing_teeth = 0;      // defective gear: consecutive teeth ground off
  double tooth_depth = 0.0;
};

// The fixed furniture of both scenarios.
struct Furniture {
  // Table: top surface at z = kTableTop; the box spans x in [x0, x1], y in [-w/2, w/2].
  static constexpr double kTableTop = 0.75;
  static constexpr double kTableX0 = -0.35;
  static constexpr double kTableX1 = 1.25;
  static constexpr double kTableWidth = 1.40;
  static constexpr double kTableThickness = 0.04;
  // Plate (kitchen): flat cylinder lying on the table.
  static constexpr double kPlateRadius = 0.10;
  static constexpr double kPlateHeight = 0.015;
  // Bins (factory): open boxes standing on the table; outer size and wall thickness.
  static constexpr double kBinSize = 0.20;
  static constexpr double kBinHeight = 0.10;
  static constexpr double kBinWall = 0.008;
  // Tray (factory): low open box holding the gears; its floor is the table (drawn 3 mm).
  static constexpr double kTrayX = 0.30;
  static constexpr double kTrayY = 0.40;
  static constexpr double kTrayWallHeight = 0.018;
  static constexpr double kTrayWall = 0.006;
  // Robot base pedestal drawn under link 1.
  static constexpr double kBaseRadius = 0.055;
  static constexpr double kBaseHeight = 0.10;
};

// The kitchen's and factory's object variants.
const std::vector<ObjectVariant>& CupVariants();
const std::vector<ObjectVariant>& KitchenExtras();  // bottle, pitcher
const std::vector<ObjectVariant>& GearVariants();   // good gears
// A defective gear of the same size as `good`: missing teeth.
ObjectVariant ChippedGear(const ObjectVariant& good);
const ObjectVariant* FindVariant(std::string_view name);

// The three-finger hand in the tool frame (z = approach, y = closing direction of the thumb;
// the tool-centre point is the origin). Finger i pivots about the tool x axis.
struct HandGeometry {
  static constexpr double kPalmRadius = 0.042;
  static constexpr double kPalmBack = -0.135;   // z of the palm's back face
  static constexpr double kPalmFront = -0.065;  // z of the palm's front face
  static constexpr double kPivotZ = -0.06;
  static constexpr double kPivotY = 0.055;      // |y| of the pivots
  static constexpr double kFingerX = 0.022;     // |x| of the two fingers opposite the thumb
  static constexpr double kFingerLength = 0.09;
  static constexpr double kFingerWidth = 0.02;
  static constexpr double kFingerThickness = 0.012;
  static constexpr double kFingerMass = 0.03;
  static constexpr double kOpenAngle = -0.35;   // rad, outward
  static constexpr double kClosedAngle = 0.65;  // rad, inward (tips cross the axis)
};

// The drawn colours of named colour words.
struct NamedColor {
  std::string_view name;
  float r, g, b;
};
const std::vector<NamedColor>& CupColors();

}  // namespace h2r::sim
