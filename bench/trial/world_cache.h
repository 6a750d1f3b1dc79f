#pragma once
/// @file
/// Collision-world parts shared by the trials of a run. In an experiment each perturbed scene is
/// planned by every planner, each trial in its own process, and each would voxelise the same
/// meshes again; the oracle voxel map is a pure function of the meshes and the resolution, so it
/// is stored once per distinct content in the run's cache folder and read back by the others.
///
/// A cache file is named by a 64-bit hash of everything the map depends on (every mesh's name,
/// category, vertices and triangles, bit for bit, and the resolution) and holds that content's
/// size and a second hash beside the map; a file that does not match in every one, is cut short
/// or cannot be read is ignored and the map built (and written) afresh, so the cache never
/// changes a result. Files are written to a per-process temporary and renamed, so trials writing
/// the same entry at once leave one whole file.
#include <cstdint>
#include <string>
#include <vector>

#include "core/collision/voxel_map.h"
#include "core/scene/scene_mesh.h"

namespace backhoe {

/// The content key of oracle_voxel_map(meshes, resolution_m): two independent 64-bit hashes.
struct WorldCacheKey {
  uint64_t name_hash = 0;   ///< names the file
  uint64_t check_hash = 0;  ///< stored in it and compared
  uint64_t content_bytes = 0;
};
WorldCacheKey oracle_map_key(const std::vector<TriangleMesh>& meshes, double resolution_m);

/// How a cached_oracle_voxel_map call was answered.
enum class WorldCacheUse { kNone, kBuilt, kRead };

/// oracle_voxel_map(meshes, resolution_m), through the cache folder `cache_dir` (created when
/// missing); an empty `cache_dir` builds without a cache. A cache folder that cannot be written
/// is logged, not fatal. `use`, when given, says whether the map was read or built.
VoxelMap cached_oracle_voxel_map(const std::vector<TriangleMesh>& meshes, double resolution_m,
                                 const std::string& cache_dir, WorldCacheUse* use = nullptr);

}  // namespace backhoe
