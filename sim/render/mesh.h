// Triangle meshes read with assimp, flattened for upload: one interleaved vertex array and one
// index array per file, with one part per material.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace h2r::render {

// A run of triangles sharing one material.
struct MeshPart {
  uint32_t first_index = 0;  // into MeshData::indices
  uint32_t index_count = 0;  // a multiple of 3
  // The material's diffuse colour (linear 0..1), used when the file names a material of its own
  // (has_diffuse); a body's colour multiplies it. Without one the body's colour is the albedo.
  std::array<float, 3> diffuse{1, 1, 1};
  bool has_diffuse = false;
  float specular = 0.25f;   // grey specular strength
  float shininess = 32.0f;  // Blinn-Phong exponent
};

struct MeshData {
  // vertices is (N, 6): position x, y, z (metres, mesh frame), unit normal x, y, z.
  std::vector<float> vertices;
  // indices is (T, 3): counter-clockwise triangles seen from outside.
  std::vector<uint32_t> indices;
  std::vector<MeshPart> parts;
  std::array<float, 3> min{0, 0, 0}, max{0, 0, 0};  // bounds of the positions
  bool inverted = false;  // the file's triangles were wound inside out and have been turned
};

// Reads `path` (any format assimp knows: OBJ, PLY, STL, glTF, ...), triangulated, with node
// transforms applied and smooth normals generated where the file has none. nullopt with the
// file and assimp's message in *error when it cannot be read or holds no triangles.
std::optional<MeshData> LoadMesh(const std::string& path, std::string* error);

// A mesh name as found in BodyState.mesh is a relative path under the mesh folder: not empty,
// not absolute, no ".." component. False with the reason in *why otherwise.
bool ValidMeshName(const std::string& name, std::string* why);

}  // namespace h2r::render
