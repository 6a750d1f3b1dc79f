// The run's world cache (bench/trial/world_cache.h): a map read back equals the one built, a
// changed mesh or resolution is another entry, and a damaged entry is rebuilt, not trusted.
#include "bench/trial/world_cache.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;

namespace backhoe {
namespace {

std::vector<TriangleMesh> site(double box_x_m) {
  Eigen::Isometry3d X_ground = Eigen::Isometry3d::Identity();
  X_ground.translation() = Eigen::Vector3d(0.0, 0.0, -0.25);
  TriangleMesh ground = box_mesh(Eigen::Vector3d(3.0, 3.0, 0.5), X_ground);
  ground.name = "terrain";
  ground.category = "terrain";
  Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
  X_box.translation() = Eigen::Vector3d(box_x_m, 0.3, 0.4);
  TriangleMesh box = box_mesh(Eigen::Vector3d(0.6, 0.5, 0.8), X_box);
  box.name = "truck";
  box.category = "truck";
  return {ground, box};
}

void expect_same(const VoxelMap& a, const VoxelMap& b) {
  EXPECT_EQ(a.resolution_m, b.resolution_m);
  EXPECT_EQ(a.occupied, b.occupied);
  EXPECT_EQ(a.terrain, b.terrain);
  EXPECT_EQ(a.unknown, b.unknown);
}

class WorldCache : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("world_cache_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(WorldCache, ReadBackEqualsTheBuiltMapAndOtherContentIsAnotherEntry) {
  const std::vector<TriangleMesh> meshes = site(0.5);
  const VoxelMap built = oracle_voxel_map(meshes, 0.1);
  ASSERT_FALSE(built.terrain.empty());
  WorldCacheUse use = WorldCacheUse::kNone;
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  EXPECT_EQ(use, WorldCacheUse::kBuilt);
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  EXPECT_EQ(use, WorldCacheUse::kRead);
  // No cache folder: built every time.
  expect_same(cached_oracle_voxel_map(meshes, 0.1, "", &use), built);
  EXPECT_EQ(use, WorldCacheUse::kNone);

  // A box moved by a micrometre, or another resolution: another key, built, not read.
  const std::vector<TriangleMesh> moved = site(0.500001);
  EXPECT_NE(oracle_map_key(moved, 0.1).name_hash, oracle_map_key(meshes, 0.1).name_hash);
  EXPECT_NE(oracle_map_key(meshes, 0.2).name_hash, oracle_map_key(meshes, 0.1).name_hash);
  expect_same(cached_oracle_voxel_map(moved, 0.1, dir_.string(), &use),
              oracle_voxel_map(moved, 0.1));
  EXPECT_EQ(use, WorldCacheUse::kBuilt);
  expect_same(cached_oracle_voxel_map(meshes, 0.2, dir_.string(), &use),
              oracle_voxel_map(meshes, 0.2));
  EXPECT_EQ(use, WorldCacheUse::kBuilt);
  size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    if (e.path().extension() == ".lock") continue;
    EXPECT_EQ(e.path().extension(), ".map") << e.path();  // no temporary left behind
    ++entries;
  }
  EXPECT_EQ(entries, 3u);
}

TEST_F(WorldCache, ADamagedEntryIsRebuiltNotTrusted) {
  const std::vector<TriangleMesh> meshes = site(0.5);
  const VoxelMap built = oracle_voxel_map(meshes, 0.1);
  cached_oracle_voxel_map(meshes, 0.1, dir_.string());
  const fs::path entry = dir_ / ("oracle-" + [&] {
                           std::ostringstream hex;
                           hex << std::hex << std::setw(16) << std::setfill('0')
                               << oracle_map_key(meshes, 0.1).name_hash;
                           return hex.str();
                         }() + ".map");
  ASSERT_TRUE(fs::exists(entry));
  const uintmax_t bytes = fs::file_size(entry);
  WorldCacheUse use = WorldCacheUse::kNone;

  fs::resize_file(entry, bytes - 12);  // one voxel short
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  EXPECT_EQ(use, WorldCacheUse::kBuilt);
  EXPECT_EQ(fs::file_size(entry), bytes);  // rewritten whole

  {  // the check hash of another content
    std::fstream f(entry, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(16);
    const char junk = 0x5a;
    f.write(&junk, 1);
  }
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  EXPECT_EQ(use, WorldCacheUse::kBuilt);
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  EXPECT_EQ(use, WorldCacheUse::kRead);
}

// Two trials of one scene at once (as --jobs 2 starts them): one builds, the other reads.
TEST_F(WorldCache, TrialsStartingTogetherBuildOnce) {
  const std::vector<TriangleMesh> meshes = site(0.5);
  const VoxelMap built = oracle_voxel_map(meshes, 0.1);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    WorldCacheUse use = WorldCacheUse::kNone;
    const VoxelMap map = cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use);
    const bool same = map.occupied == built.occupied && map.terrain == built.terrain;
    _exit(!same ? 3 : use == WorldCacheUse::kBuilt ? 1 : 0);
  }
  WorldCacheUse use = WorldCacheUse::kNone;
  expect_same(cached_oracle_voxel_map(meshes, 0.1, dir_.string(), &use), built);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_NE(WEXITSTATUS(status), 3) << "the child's map differs";
  EXPECT_EQ((use == WorldCacheUse::kBuilt ? 1 : 0) + WEXITSTATUS(status), 1);
}

}  // namespace
}  // namespace backhoe
