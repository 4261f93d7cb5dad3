// Small scenes for the renderer tests: mesh files written into a temporary asset folder (a unit
// cube and a unit cylinder, centred on their origin) and bodies that use them.
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "interfaces/messages.h"

namespace h2r::render::testing {

// A fresh folder <tmp>/<name>-<random>/meshes with cube.obj (edge 1) and cylinder.obj
// (diameter 1, height 1, axis z, 32 sides), both centred on the origin. Removed on destruction.
class TempAssets {
 public:
  explicit TempAssets(const std::string& name) {
    std::random_device entropy;
    dir_ = std::filesystem::temp_directory_path() /
           (name + "-" + std::to_string(entropy()) + std::to_string(entropy()));
    std::filesystem::create_directories(dir_ / "meshes");
    WriteCube(dir_ / "meshes" / "cube.obj");
    WriteCylinder(dir_ / "meshes" / "cylinder.obj", 32);
  }
  ~TempAssets() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempAssets(const TempAssets&) = delete;
  TempAssets& operator=(const TempAssets&) = delete;

  std::string dir() const { return dir_.string(); }
  std::filesystem::path mesh_dir() const { return dir_ / "meshes"; }

 private:
  static void WriteCube(const std::filesystem::path& path) {
    std::ofstream out(path);
    out << "# unit cube\n";
    for (int i = 0; i < 8; ++i) {
      out << "v " << ((i & 1) ? 0.5 : -0.5) << " " << ((i & 2) ? 0.5 : -0.5) << " "
          << ((i & 4) ? 0.5 : -0.5) << "\n";
    }
    // Counter-clockwise seen from outside (OBJ indices start at 1).
    out << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  }
  static void WriteCylinder(const std::filesystem::path& path, int sides) {
    std::ofstream out(path);
    out << "# unit cylinder\n";
    const double pi = 3.14159265358979323846;
    for (int i = 0; i < sides; ++i) {
      const double a = 2 * pi * i / sides;
      out << "v " << 0.5 * std::cos(a) << " " << 0.5 * std::sin(a) << " -0.5\n";
      out << "v " << 0.5 * std::cos(a) << " " << 0.5 * std::sin(a) << " 0.5\n";
    }
    for (int i = 0; i < sides; ++i) {
      const int b0 = 2 * i + 1, t0 = 2 * i + 2;
      const int b1 = 2 * ((i + 1) % sides) + 1, t1 = 2 * ((i + 1) % sides) + 2;
      out << "f " << b0 << " " << b1 << " " << t1 << " " << t0 << "\n";
    }
    out << "f";
    for (int i = sides - 1; i >= 0; --i) out << " " << 2 * i + 1;
    out << "\nf";
    for (int i = 0; i < sides; ++i) out << " " << 2 * i + 2;
    out << "\n";
  }

  std::filesystem::path dir_;
};

// A body of mesh `mesh` scaled to `size` (full extents, metres), centred at (x, y, z).
inline BodyState Body(const std::string& name, const std::string& mesh, Vec3 size, Vec3 center,
                      uint16_t label, Rgba color = {0.7f, 0.3f, 0.2f, 1.0f}, Quat q = {}) {
  BodyState b;
  b.name = name;
  b.mesh = mesh;
  b.scale = size;
  b.pose.position = center;
  b.pose.orientation = q;
  b.label = label;
  b.color = color;
  return b;
}

// The table: a 1.6 x 1.2 m slab whose top is at z = 0.75, centred at x = 0.5.
inline BodyState Table(uint16_t label = 1) {
  return Body("table", "cube.obj", {1.6, 1.2, 0.05}, {0.5, 0.0, 0.725}, label,
              {0.55f, 0.42f, 0.30f, 1.0f});
}

}  // namespace h2r::render::testing
