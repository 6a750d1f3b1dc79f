#include "core/export/mesh_io.h"

#include <assimp/material.h>
#include <assimp/scene.h>
#include <assimp/Exporter.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/io/atomic_write.h"

namespace backhoe {

namespace fs = std::filesystem;

namespace {

aiMesh* to_ai_mesh(const ColoredMesh& layer) {
  auto mesh = std::make_unique<aiMesh>();
  mesh->mName = aiString(layer.name);
  mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  mesh->mMaterialIndex = 0;
  mesh->mNumVertices = static_cast<unsigned>(layer.vertices.size());
  mesh->mVertices = new aiVector3D[mesh->mNumVertices];
  mesh->mColors[0] = new aiColor4D[mesh->mNumVertices];
  for (size_t i = 0; i < layer.vertices.size(); ++i) {
    const Eigen::Vector3d& v = layer.vertices[i];
    mesh->mVertices[i] =
        aiVector3D(static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z()));
    const Rgba& c = layer.colors[i];
    mesh->mColors[0][i] = aiColor4D(c[0], c[1], c[2], c[3]);
  }
  mesh->mNumFaces = static_cast<unsigned>(layer.triangles.size());
  mesh->mFaces = new aiFace[mesh->mNumFaces];
  for (size_t f = 0; f < layer.triangles.size(); ++f) {
    aiFace& face = mesh->mFaces[f];
    face.mNumIndices = 3;
    face.mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) face.mIndices[k] = static_cast<unsigned>(layer.triangles[f][k]);
  }
  return mesh.release();
}

void check_layer(const ColoredMesh& layer) {
  if (layer.colors.size() != layer.vertices.size()) {
    throw std::invalid_argument("layer '" + layer.name +
                                "': " + std::to_string(layer.vertices.size()) + " vertices but " +
                                std::to_string(layer.colors.size()) + " colours");
  }
  const int n = static_cast<int>(layer.vertices.size());
  for (const Eigen::Vector3i& t : layer.triangles) {
    if ((t.array() < 0).any() || (t.array() >= n).any()) {
      throw std::invalid_argument("layer '" + layer.name + "': triangle index out of range");
    }
  }
}

uint8_t to_byte(float v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

}  // namespace

void write_glb(const std::vector<ColoredMesh>& layers, const std::string& path) {
  std::vector<const ColoredMesh*> used;
  std::set<std::string> names;
  for (const ColoredMesh& layer : layers) {
    check_layer(layer);
    if (!names.insert(layer.name).second) {
      throw std::invalid_argument("write_glb: two layers are called '" + layer.name + "'");
    }
    if (!layer.empty()) used.push_back(&layer);
  }
  if (used.empty()) throw std::invalid_argument("write_glb " + path + ": no layer has triangles");

  aiScene scene;  // owns everything below and frees it
  scene.mNumMaterials = 1;
  scene.mMaterials = new aiMaterial*[1];
  scene.mMaterials[0] = new aiMaterial();
  {
    aiMaterial& m = *scene.mMaterials[0];
    const aiString name("vertex_colours");
    m.AddProperty(&name, AI_MATKEY_NAME);
    const aiColor4D white(1.0f, 1.0f, 1.0f, 1.0f);
    m.AddProperty(&white, 1, AI_MATKEY_BASE_COLOR);
    m.AddProperty(&white, 1, AI_MATKEY_COLOR_DIFFUSE);
    const float metallic = 0.0f, roughness = 0.85f;
    m.AddProperty(&metallic, 1, AI_MATKEY_METALLIC_FACTOR);
    m.AddProperty(&roughness, 1, AI_MATKEY_ROUGHNESS_FACTOR);
  }
  scene.mNumMeshes = static_cast<unsigned>(used.size());
  scene.mMeshes = new aiMesh*[used.size()];
  for (size_t i = 0; i < used.size(); ++i) scene.mMeshes[i] = to_ai_mesh(*used[i]);

  scene.mRootNode = new aiNode("backhoe_world");
  // W is z up; glTF is y up: x' = x, y' = z, z' = -y.
  scene.mRootNode->mTransformation = aiMatrix4x4(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1);
  scene.mRootNode->mNumChildren = static_cast<unsigned>(used.size());
  scene.mRootNode->mChildren = new aiNode*[used.size()];
  for (size_t i = 0; i < used.size(); ++i) {
    auto* node = new aiNode(used[i]->name);
    node->mParent = scene.mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{static_cast<unsigned>(i)};
    scene.mRootNode->mChildren[i] = node;
  }

  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, "glb2");
  if (!blob) {
    throw std::runtime_error("cannot write " + path +
                             ": assimp glb2 export failed: " + exporter.GetErrorString());
  }
  write_atomically(
      path, std::string(static_cast<const char*>(blob->data), static_cast<size_t>(blob->size)));
}

void write_ply(const ColoredMesh& mesh, const std::string& path) {
  check_layer(mesh);
  std::ostringstream out(std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\ncomment backhoe-bench layer " << mesh.name
      << " (world frame, z up, metres)\nelement vertex " << mesh.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "property uchar green\nproperty uchar blue\nproperty uchar alpha\nelement face "
      << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  static_assert(sizeof(float) == 4 && sizeof(int32_t) == 4, "PLY float and int are 4 bytes");
  auto put = [&out](const void* data, size_t n) {
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
  };
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const float xyz[3] = {static_cast<float>(mesh.vertices[i].x()),
                          static_cast<float>(mesh.vertices[i].y()),
                          static_cast<float>(mesh.vertices[i].z())};
    put(xyz, sizeof xyz);
    const uint8_t rgba[4] = {to_byte(mesh.colors[i][0]), to_byte(mesh.colors[i][1]),
                             to_byte(mesh.colors[i][2]), to_byte(mesh.colors[i][3])};
    put(rgba, sizeof rgba);
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const uint8_t three = 3;
    put(&three, 1);
    const int32_t idx[3] = {t[0], t[1], t[2]};
    put(idx, sizeof idx);
  }
  write_atomically(path, out.str());
}

}  // namespace backhoe
