#include "sim/render/mesh.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <utility>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

namespace h2r::render {

bool ValidMeshName(const std::string& name, std::string* why) {
  if (name.empty()) {
    *why = "empty mesh name";
    return false;
  }
  const std::filesystem::path path(name);
  if (path.is_absolute()) {
    *why = "mesh name '" + name + "' is an absolute path";
    return false;
  }
  for (const std::filesystem::path& part : path) {
    if (part == "..") {
      *why = "mesh name '" + name + "' leaves the mesh folder";
      return false;
    }
  }
  return true;
}

void SplitIntoChunks(MeshData* mesh, uint32_t min_triangles, uint32_t max_triangles) {
  min_triangles = std::max<uint32_t>(min_triangles, 1);
  max_triangles = std::max(max_triangles, min_triangles);
  const std::vector<float>& v = mesh->vertices;
  const size_t vertex_count = v.size() / 6;
  // Connected pieces: union-find over vertices, joined by triangles and by equal positions.
  std::vector<uint32_t> parent(vertex_count);
  std::iota(parent.begin(), parent.end(), 0u);
  const auto find = [&parent](uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  const auto unite = [&](uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  std::map<std::array<float, 3>, uint32_t> by_position;
  for (uint32_t i = 0; i < vertex_count; ++i) {
    const auto [it, fresh] = by_position.try_emplace({v[6 * i], v[6 * i + 1], v[6 * i + 2]}, i);
    if (!fresh) unite(i, it->second);
  }
  const std::vector<uint32_t>& idx = mesh->indices;
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    unite(idx[t], idx[t + 1]);
    unite(idx[t], idx[t + 2]);
  }
  for (MeshPart& part : mesh->parts) {
    part.chunks.clear();
    const uint32_t end = part.first_index + part.index_count;
    uint32_t piece = 0;
    for (uint32_t t = part.first_index; t + 2 < end; t += 3) {
      const uint32_t this_piece = find(idx[t]);
      MeshChunk* chunk = part.chunks.empty() ? nullptr : &part.chunks.back();
      const uint32_t triangles = chunk ? chunk->index_count / 3 : 0;
      if (chunk == nullptr || triangles >= max_triangles ||
          (this_piece != piece && triangles >= min_triangles)) {
        part.chunks.push_back({t, 0, {INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}});
        chunk = &part.chunks.back();
      }
      piece = this_piece;
      chunk->index_count += 3;
      for (int k = 0; k < 3; ++k) {
        const float* p = &v[6 * static_cast<size_t>(idx[t + k])];
        for (int i = 0; i < 3; ++i) {
          chunk->min[i] = std::min(chunk->min[i], p[i]);
          chunk->max[i] = std::max(chunk->max[i], p[i]);
        }
      }
    }
  }
}

std::optional<MeshData> LoadMesh(const std::string& path, std::string* error) {
  // Read and flatten: triangles only, node transforms baked in, normals where missing (flat
  // across edges sharper than 60 degrees), one mesh per material.
  Assimp::Importer importer;
  importer.SetPropertyFloat(AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, 60.0f);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_GenSmoothNormals | aiProcess_JoinIdenticalVertices |
                aiProcess_PreTransformVertices | aiProcess_SortByPType |
                aiProcess_OptimizeMeshes);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) {
    *error = path + ": " + importer.GetErrorString();
    return std::nullopt;
  }

  MeshData data;
  data.min = {INFINITY, INFINITY, INFINITY};
  data.max = {-INFINITY, -INFINITY, -INFINITY};
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if ((mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0 || !mesh->HasNormals()) continue;
    const auto base = static_cast<uint32_t>(data.vertices.size() / 6);
    // Vertices: position and normal, interleaved.
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      aiVector3D n = mesh->mNormals[v];
      const float length = n.Length();
      if (std::isfinite(length) && length > 0) n /= length;
      else n = aiVector3D(0, 0, 1);
      data.vertices.insert(data.vertices.end(), {p.x, p.y, p.z, n.x, n.y, n.z});
      const float position[3] = {p.x, p.y, p.z};
      for (int i = 0; i < 3; ++i) {
        data.min[i] = std::min(data.min[i], position[i]);
        data.max[i] = std::max(data.max[i], position[i]);
      }
    }
    // Triangles of this material.
    MeshPart part;
    part.first_index = static_cast<uint32_t>(data.indices.size());
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int i = 0; i < 3; ++i) data.indices.push_back(base + face.mIndices[i]);
    }
    part.index_count = static_cast<uint32_t>(data.indices.size()) - part.first_index;
    if (part.index_count == 0) continue;
    // Material: diffuse, specular strength and exponent where the file defines them.
    if (mesh->mMaterialIndex < scene->mNumMaterials) {
      const aiMaterial* material = scene->mMaterials[mesh->mMaterialIndex];
      aiString name;
      material->Get(AI_MATKEY_NAME, name);
      aiColor3D diffuse(1, 1, 1), specular(0, 0, 0);
      if (std::string(name.C_Str()) != AI_DEFAULT_MATERIAL_NAME &&
          material->Get(AI_MATKEY_COLOR_DIFFUSE, diffuse) == AI_SUCCESS) {
        part.diffuse = {diffuse.r, diffuse.g, diffuse.b};
        part.has_diffuse = true;
      }
      if (material->Get(AI_MATKEY_COLOR_SPECULAR, specular) == AI_SUCCESS &&
          std::string(name.C_Str()) != AI_DEFAULT_MATERIAL_NAME) {
        part.specular = std::clamp((specular.r + specular.g + specular.b) / 3.0f, 0.0f, 1.0f);
      }
      float shininess = 0;
      if (material->Get(AI_MATKEY_SHININESS, shininess) == AI_SUCCESS && shininess >= 1.0f) {
        part.shininess = std::min(shininess, 512.0f);
      }
    }
    data.parts.push_back(part);
  }
  if (data.indices.empty()) {
    *error = path + ": no triangles";
    return std::nullopt;
  }
  // A closed mesh wound clockwise seen from outside has a negative signed volume: turn its
  // triangles round (and its normals with them, where the file gave them inward).
  double volume6 = 0;
  const auto position = [&data](uint32_t i) {
    return std::array<double, 3>{data.vertices[6 * i], data.vertices[6 * i + 1],
                                 data.vertices[6 * i + 2]};
  };
  for (size_t t = 0; t + 2 < data.indices.size(); t += 3) {
    const auto a = position(data.indices[t]), b = position(data.indices[t + 1]),
               c = position(data.indices[t + 2]);
    volume6 += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
               a[2] * (b[0] * c[1] - b[1] * c[0]);
  }
  if (volume6 < 0) {
    for (size_t t = 0; t + 2 < data.indices.size(); t += 3) {
      std::swap(data.indices[t + 1], data.indices[t + 2]);
    }
    data.inverted = true;
  }
  // Normals must point the way the (now outward) windings face.
  double agreement = 0;
  for (size_t t = 0; t + 2 < data.indices.size(); t += 3) {
    const auto a = position(data.indices[t]), b = position(data.indices[t + 1]),
               c = position(data.indices[t + 2]);
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double face[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                            u[0] * v[1] - u[1] * v[0]};
    for (int k = 0; k < 3; ++k) {
      const float* n = &data.vertices[6 * data.indices[t + k] + 3];
      agreement += face[0] * n[0] + face[1] * n[1] + face[2] * n[2];
    }
  }
  if (agreement < 0) {
    for (size_t i = 0; i < data.vertices.size(); i += 6) {
      for (int k = 3; k < 6; ++k) data.vertices[i + k] = -data.vertices[i + k];
    }
  }
  SplitIntoChunks(&data);
  return data;
}

}  // namespace h2r::render
