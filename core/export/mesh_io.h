#pragma once
/// @file
/// Writing coloured meshes: glTF 2.0 binary (.glb) through assimp's exporter, one node per layer,
/// and binary little-endian PLY with uchar red/green/blue/alpha vertex colours (the properties
/// MeshLab, CloudCompare, Blender and assimp read). Files are written to a temporary name in the
/// same folder and renamed, so a reader never sees half a file.
#include <string>
#include <vector>

#include "core/export/colored_mesh.h"

namespace backhoe {

/// Writes the non-empty layers as one glTF binary: a root node "backhoe_world" carrying the
/// rotation from the world frame W (z up) to glTF's y-up convention, with one child node per
/// layer named `layer.name` holding one mesh of the same name (vertex colours in COLOR_0, a
/// rough non-metallic white material so the colours show as they are). Vertices stay in W [m].
/// Throws std::invalid_argument if no layer has triangles or two layers share a name, and
/// std::runtime_error naming the path when assimp cannot write it.
void write_glb(const std::vector<ColoredMesh>& layers, const std::string& path);

/// Writes one mesh as binary PLY (vertex x y z as float, red green blue alpha as uchar; faces as
/// uchar count + int indices). Throws std::runtime_error naming the path on failure.
void write_ply(const ColoredMesh& mesh, const std::string& path);

}  // namespace backhoe
