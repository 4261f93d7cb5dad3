// Writes the Wavefront OBJ (+MTL) meshes of every body the simulator reports, from the same
// catalog (sim/catalog.h) and kinematics (sim/kinematics.h) the ODE world is built from, so
// the drawn shapes match the collision shapes. Usage: h2r-make-meshes [out_dir]
// (default: the source tree's sim/assets/meshes). Output is deterministic.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "sim/assets.h"
#include "sim/catalog.h"
#include "sim/kinematics.h"

namespace {

using h2r::sim::Furniture;
using h2r::sim::HandGeometry;
using Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

// A triangle mesh with per-face normals computed on write.
struct Mesh {
  std::vector<Vector3d> v;
  std::vector<std::array<int, 3>> f;
  int Add(const Vector3d& p) {
    v.push_back(p);
    return static_cast<int>(v.size()) - 1;
  }
  void Tri(int a, int b, int c) { f.push_back({a, b, c}); }
  void Quad(int a, int b, int c, int d) {
    Tri(a, b, c);
    Tri(a, c, d);
  }
  void Append(const Mesh& m, const Eigen::Isometry3d& t = Eigen::Isometry3d::Identity()) {
    const int base = static_cast<int>(v.size());
    for (const Vector3d& p : m.v) v.push_back(t * p);
    for (const auto& tri : m.f) f.push_back({tri[0] + base, tri[1] + base, tri[2] + base});
  }
};

Mesh Box(const Vector3d& lo, const Vector3d& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.Add({(i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()});
  }
  m.Quad(0, 2, 3, 1);  // -z
  m.Quad(4, 5, 7, 6);  // +z
  m.Quad(0, 1, 5, 4);  // -y
  m.Quad(2, 6, 7, 3);  // +y
  m.Quad(0, 4, 6, 2);  // -x
  m.Quad(1, 3, 7, 5);  // +x
  return m;
}

// A closed polygonal prism: profile (counter-clockwise, in xy) from z0 to z1.
Mesh Prism(const std::vector<Eigen::Vector2d>& profile, double z0, double z1) {
  Mesh m;
  const int n = static_cast<int>(profile.size());
  for (const auto& p : profile) m.Add({p.x(), p.y(), z0});
  for (const auto& p : profile) m.Add({p.x(), p.y(), z1});
  const int c0 = m.Add({0, 0, z0}), c1 = m.Add({0, 0, z1});
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.Quad(i, j, n + j, n + i);
    m.Tri(c0, j, i);
    m.Tri(c1, n + i, n + j);
  }
  return m;
}

std::vector<Eigen::Vector2d> Circle(double r, int n) {
  std::vector<Eigen::Vector2d> p;
  for (int i = 0; i < n; ++i) p.push_back({r * std::cos(2 * kPi * i / n), r * std::sin(2 * kPi * i / n)});
  return p;
}

Mesh Cylinder(double r, double z0, double z1, int n = 32) { return Prism(Circle(r, n), z0, z1); }

// Open tube (cup wall) with a bottom: outer radius r, wall w, from z0 to z1.
Mesh Cup(double r, double w, double z0, double z1, int n = 40) {
  Mesh m;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    const Vector3d d(std::cos(a), std::sin(a), 0);
    m.Add(r * d + Vector3d(0, 0, z0));
    m.Add(r * d + Vector3d(0, 0, z1));
    m.Add((r - w) * d + Vector3d(0, 0, z1));
    m.Add((r - w) * d + Vector3d(0, 0, z0 + w));
  }
  const int c0 = m.Add({0, 0, z0}), c1 = m.Add({0, 0, z0 + w});
  for (int i = 0; i < n; ++i) {
    const int a = 4 * i, b = 4 * ((i + 1) % n);
    m.Quad(a, b, b + 1, a + 1);          // outside
    m.Quad(a + 1, b + 1, b + 2, a + 2);  // rim
    m.Quad(a + 2, b + 2, b + 3, a + 3);  // inside
    m.Tri(c0, b, a);                     // bottom
    m.Tri(c1, a + 3, b + 3);             // inner floor
  }
  return m;
}

// A capsule between a and b.
Mesh Capsule(const Vector3d& a, const Vector3d& b, double r, int n = 20, int rings = 6) {
  Mesh m;
  const Vector3d axis = (b - a).norm() > 1e-9 ? Vector3d((b - a).normalized()) : Vector3d::UnitZ();
  const Eigen::Matrix3d rot = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis).toRotationMatrix();
  // Rings from the bottom pole to the top pole.
  std::vector<std::pair<double, double>> prof;  // (z offset, radius) in local frame
  for (int i = 0; i <= rings; ++i) {
    const double t = -kPi / 2 + (kPi / 2) * i / rings;
    prof.push_back({r * std::sin(t), r * std::cos(t)});
  }
  const double len = (b - a).norm();
  for (int i = 0; i <= rings; ++i) {
    const double t = (kPi / 2) * i / rings;
    prof.push_back({len + r * std::sin(t), r * std::cos(t)});
  }
  for (const auto& [z, rr] : prof) {
    for (int j = 0; j < n; ++j) {
      const double ang = 2 * kPi * j / n;
      m.Add(a + rot * Vector3d(rr * std::cos(ang), rr * std::sin(ang), z));
    }
  }
  for (size_t i = 0; i + 1 < prof.size(); ++i) {
    for (int j = 0; j < n; ++j) {
      const int k = static_cast<int>(i) * n;
      const int jn = (j + 1) % n;
      m.Quad(k + j, k + jn, k + n + jn, k + n + j);
    }
  }
  return m;
}


// A spur gear: tips at `radius`, roots at radius - depth, `teeth` teeth of which
// `missing` consecutive ones are ground off; thickness along z, centred.
Mesh Gear(double radius, double depth, int teeth, int missing, double thickness) {
  std::vector<Eigen::Vector2d> p;
  const int per = 4;
  for (int t = 0; t < teeth; ++t) {
    const bool ground = t < missing;
    for (int s = 0; s < per; ++s) {
      const double a = 2 * kPi * (t + s / static_cast<double>(per)) / teeth;
      const bool tip = !ground && (s == 1 || s == 2);
      const double r = tip ? radius : radius - depth;
      p.push_back({r * std::cos(a), r * std::sin(a)});
    }
  }
  Mesh m = Prism(p, -thickness / 2, thickness / 2);
  // A hub ring drawn slightly proud of the faces.
  m.Append(Cylinder(0.35 * radius, thickness / 2, thickness / 2 + 0.002, 20));
  return m;
}

Mesh Handle(double r, double z0, double z1) {
  // A bent bar on the +x side of a cup, from z0 to z1, 1 cm thick.
  Mesh m;
  const double w = 0.012;
  const double out = r + 0.025;
  m.Append(Box({r - 0.004, -w / 2, z1 - w}, {out, w / 2, z1}));
  m.Append(Box({r - 0.004, -w / 2, z0}, {out, w / 2, z0 + w}));
  m.Append(Box({out - w, -w / 2, z0}, {out, w / 2, z1}));
  return m;
}

bool Write(const std::string& dir, const std::string& name, const Mesh& m, float r, float g, float b) {
  const std::string obj = dir + "/" + name + ".obj";
  const std::string mtl = dir + "/" + name + ".mtl";
  std::ofstream o(obj), t(mtl);
  if (!o || !t) {
    std::cerr << "h2r-make-meshes: cannot write " << obj << "\n";
    return false;
  }
  t << "# " << name << ": generated by h2r-make-meshes from sim/catalog.h\n"
    << "newmtl " << name << "\n";
  char buf[160];
  std::snprintf(buf, sizeof(buf), "Ka 0.1 0.1 0.1\nKd %.3f %.3f %.3f\nKs 0.2 0.2 0.2\nNs 20\nd 1\n", r, g, b);
  t << buf;
  o << "# " << name << ": generated by h2r-make-meshes from sim/catalog.h (metres, z up)\n"
    << "mtllib " << name << ".mtl\n"
    << "o " << name << "\n";
  for (const Vector3d& p : m.v) {
    std::snprintf(buf, sizeof(buf), "v %.5f %.5f %.5f\n", p.x(), p.y(), p.z());
    o << buf;
  }
  for (const auto& f : m.f) {
    const Vector3d n = (m.v[f[1]] - m.v[f[0]]).cross(m.v[f[2]] - m.v[f[0]]);
    const Vector3d u = n.norm() > 1e-12 ? Vector3d(n.normalized()) : Vector3d::UnitZ();
    std::snprintf(buf, sizeof(buf), "vn %.4f %.4f %.4f\n", u.x(), u.y(), u.z());
    o << buf;
  }
  o << "usemtl " << name << "\ns off\n";
  for (size_t i = 0; i < m.f.size(); ++i) {
    const auto& f = m.f[i];
    o << "f " << f[0] + 1 << "//" << i + 1 << " " << f[1] + 1 << "//" << i + 1 << " " << f[2] + 1
      << "//" << i + 1 << "\n";
  }
  return static_cast<bool>(o);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : h2r::sim::AssetDir() + "/meshes";
  std::filesystem::create_directories(dir);
  bool ok = true;
  // Objects: centred on their centre of mass, axis along z (as the ODE cylinders).
  for (const auto* list : {&h2r::sim::CupVariants(), &h2r::sim::KitchenExtras()}) {
    for (const auto& v : *list) {
      Mesh m;
      const double h = v.height / 2;
      if (v.category == "bottle") {
        m.Append(Cylinder(v.radius, -h, h - 0.06));
        m.Append(Capsule({0, 0, h - 0.06}, {0, 0, h - 0.03}, v.radius * 0.5));
        m.Append(Cylinder(0.013, h - 0.03, h));
      } else {
        m.Append(Cup(v.radius, 0.004, -h, h));
      }
      if (v.handle) m.Append(Handle(v.radius, -h + 0.02, h - 0.015));
      ok &= Write(dir, std::string(v.name), m, 1, 1, 1);
    }
  }
  for (const auto& g : h2r::sim::GearVariants()) {
    for (const auto& v : {g, h2r::sim::ChippedGear(g)}) {
      ok &= Write(dir, std::string(v.name),
                  Gear(v.radius, v.tooth_depth, v.teeth, v.missing_teeth, v.height), 1, 1, 1);
    }
  }
  // Furniture: origin on the table top, at the piece's centre.
  {
    Mesh t;
    const double hx = (Furniture::kTableX1 - Furniture::kTableX0) / 2, hy = Furniture::kTableWidth / 2;
    t.Append(Box({-hx, -hy, -Furniture::kTableThickness}, {hx, hy, 0}));
    for (double sx : {-1.0, 1.0}) {
      for (double sy : {-1.0, 1.0}) {
        const Vector3d c(sx * (hx - 0.06), sy * (hy - 0.06), 0);
        t.Append(Box(c + Vector3d(-0.03, -0.03, -Furniture::kTableTop), c + Vector3d(0.03, 0.03, -Furniture::kTableThickness)));
      }
    }
    ok &= Write(dir, "table", t, 1, 1, 1);
  }
  {
    Mesh p = Cylinder(Furniture::kPlateRadius, 0, Furniture::kPlateHeight, 48);
    ok &= Write(dir, "plate", p, 1, 1, 1);
  }
  {
    Mesh b;
    const double s = Furniture::kBinSize / 2, w = Furniture::kBinWall, h = Furniture::kBinHeight;
    b.Append(Box({-s, -s, 0}, {-s + w, s, h}));
    b.Append(Box({s - w, -s, 0}, {s, s, h}));
    b.Append(Box({-s, -s, 0}, {s, -s + w, h}));
    b.Append(Box({-s, s - w, 0}, {s, s, h}));
    b.Append(Box({-s, -s, 0}, {s, s, 0.002}));
    ok &= Write(dir, "bin", b, 1, 1, 1);
  }
  {
    Mesh t;
    const double hx = Furniture::kTrayX / 2, hy = Furniture::kTrayY / 2;
    const double w = Furniture::kTrayWall, h = Furniture::kTrayWallHeight;
    t.Append(Box({-hx, -hy, 0}, {-hx + w, hy, h}));
    t.Append(Box({hx - w, -hy, 0}, {hx, hy, h}));
    t.Append(Box({-hx, -hy, 0}, {hx, -hy + w, h}));
    t.Append(Box({-hx, hy - w, 0}, {hx, hy, h}));
    t.Append(Box({-hx, -hy, -0.0015}, {hx, hy, 0.0002}));
    ok &= Write(dir, "tray", t, 1, 1, 1);
  }
  {
    // A seated person facing +x (the simulator turns it to face the robot), origin on the floor.
    // Coarser than the objects (it is scenery: only the forearms reach into the robot's view,
    // the legs are under the table): 16 x 4 facets for the arms and head, 12 x 3 for the rest,
    // 1716 triangles instead of 4172, which the renderer draws twice per frame.
    Mesh p;
    p.Append(Box({-0.25, -0.22, 0.40}, {0.15, 0.22, 0.45}));                   // seat
    p.Append(Capsule({-0.05, 0, 0.55}, {-0.08, 0, 0.95}, 0.16, 12, 3));        // torso
    p.Append(Capsule({-0.06, 0, 1.20}, {-0.06, 0, 1.20}, 0.10, 16, 4));        // head
    p.Append(Capsule({-0.02, 0.2, 1.0}, {0.2, 0.2, 0.82}, 0.045, 16, 4));      // arms
    p.Append(Capsule({-0.02, -0.2, 1.0}, {0.2, -0.2, 0.82}, 0.045, 16, 4));
    p.Append(Capsule({0.0, 0.1, 0.5}, {0.3, 0.1, 0.48}, 0.07, 12, 3));          // thighs
    p.Append(Capsule({0.0, -0.1, 0.5}, {0.3, -0.1, 0.48}, 0.07, 12, 3));
    p.Append(Capsule({0.32, 0.1, 0.45}, {0.34, 0.1, 0.05}, 0.055, 12, 3));      // shins
    p.Append(Capsule({0.32, -0.1, 0.45}, {0.34, -0.1, 0.05}, 0.055, 12, 3));
    ok &= Write(dir, "person", p, 1, 1, 1);
  }
  // The robot: pedestal (origin on the table top), links in their ODE body frames, fingers.
  ok &= Write(dir, "jaco_base", Cylinder(Furniture::kBaseRadius, 0, Furniture::kBaseHeight), 1, 1, 1);
  for (int i = 1; i <= h2r::sim::kArmDof; ++i) {
    const h2r::sim::LinkSegment s = h2r::sim::LinkSegmentOf(i);
    const Vector3d o = h2r::sim::LinkBodyOrigin(i);
    // 16 x 4 facets (288 triangles a link, not 520): at 320 x 240 a link is at most ~40 pixels
    // across, where finer facets only cost the software renderer time.
    Mesh m;
    if ((s.b - s.a).norm() < 0.03) {
      const Vector3d c = (s.a + s.b) / 2 - o;
      m.Append(Capsule(c, c, s.radius, 16, 4));
    } else {
      m.Append(Capsule(s.a - o, s.b - o, s.radius, 16, 4));
    }
    if (i == h2r::sim::kArmDof) {
      Mesh palm = Cylinder(HandGeometry::kPalmRadius, HandGeometry::kPalmBack, HandGeometry::kPalmFront);
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.translation() = -o;
      m.Append(palm, t);
    }
    ok &= Write(dir, "jaco_link_" + std::to_string(i), m, 1, 1, 1);
  }
  {
    const double hx = HandGeometry::kFingerWidth / 2, hy = HandGeometry::kFingerThickness / 2,
                 hz = HandGeometry::kFingerLength / 2;
    ok &= Write(dir, "jaco_finger", Box({-hx, -hy, -hz}, {hx, hy, hz}), 1, 1, 1);
  }
  if (!ok) return 1;
  std::cout << "h2r-make-meshes: wrote meshes to " << dir << "\n";
  return 0;
}
