// Triangle meshes read with assimp, flattened for upload: one interleaved vertex array and one
// index array per file, with one part per material.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace h2r::render {

// A run of consecutive triangles of one part that lie close together (one connected piece of the
// surface, or a few small pieces in a row), with the bounds of their vertices: the renderer
// skips a chunk whose box is outside the view, without changing the order of what it draws.
struct MeshChunk {
  uint32_t first_index = 0;  // into MeshData::indices, inside its part
  uint32_t index_count = 0;  // a multiple of 3
  std::array<float, 3> min{0, 0, 0}, max{0, 0, 0};  // bounds of the chunk's positions
};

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
  // The part's triangles split into chunks, in order; together they cover
  // [first_index, first_index + index_count) exactly once.
  std::vector<MeshChunk> chunks;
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
// transforms applied and smooth normals generated where the file has none, and each part split
// into chunks (SplitIntoChunks). nullopt with the
// file and assimp's message in *error when it cannot be read or holds no triangles.
std::optional<MeshData> LoadMesh(const std::string& path, std::string* error);

// Splits every part of `mesh` into chunks: a new chunk starts where the triangles pass from one
// connected piece of the surface to another (triangles sharing a vertex position are
// connected), once the current chunk holds at least `min_triangles`, and whenever it reaches
// `max_triangles`. The triangles keep their order.
void SplitIntoChunks(MeshData* mesh, uint32_t min_triangles = 64, uint32_t max_triangles = 1024);

// A mesh name as found in BodyState.mesh is a relative path under the mesh folder: not empty,
// not absolute, no ".." component. False with the reason in *why otherwise.
bool ValidMeshName(const std::string& name, std::string* why);

}  // namespace h2r::render
