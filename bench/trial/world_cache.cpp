#include "bench/trial/world_cache.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

namespace fs = std::filesystem;

namespace backhoe {
namespace {

constexpr std::array<char, 8> kMagic = {'B', 'H', 'O', 'R', 'A', 'C', 'L', '2'};

// Two FNV-1a hashes of the same byte stream from different offsets and primes' mixes: the
// file name needs one, the check inside the file the other.
class ContentHash {
 public:
  void bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) {
      a_ = (a_ ^ p[i]) * 0x100000001b3ULL;
      b_ = (b_ ^ p[i]) * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL;
    }
    size_ += n;
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof(T));
  }
  void text(const std::string& s) {
    value(static_cast<uint64_t>(s.size()));
    bytes(s.data(), s.size());
  }
  WorldCacheKey key() const { return {a_, b_, size_}; }

 private:
  uint64_t a_ = 0xcbf29ce484222325ULL;
  uint64_t b_ = 0x84222325cbf29ce4ULL;
  uint64_t size_ = 0;
};

// The file: this header, the occupied voxels as runs along z (x, y, first z, length; the keys
// are sorted x, y, z), then one bit per occupied voxel for its terrain label (terrain is a
// subset of occupied).
struct Header {
  std::array<char, 8> magic = kMagic;
  uint64_t name_hash = 0, check_hash = 0, content_bytes = 0;
  double resolution_m = 0.0;
  uint64_t occupied = 0, runs = 0, terrain = 0;
};

uint64_t entry_bytes(const Header& h) {
  return sizeof(Header) + 16 * h.runs + (h.occupied + 7) / 8;
}

fs::path entry_path(const std::string& cache_dir, const WorldCacheKey& key) {
  std::ostringstream name;
  name << "oracle-" << std::hex << std::setw(16) << std::setfill('0') << key.name_hash << ".map";
  return fs::path(cache_dir) / name.str();
}

std::vector<int32_t> runs_of(const std::vector<VoxelKey>& keys) {
  std::vector<int32_t> runs;
  for (size_t i = 0; i < keys.size(); ++i) {
    const VoxelKey& k = keys[i];
    const size_t n = runs.size();
    if (n > 0 && runs[n - 4] == k(0) && runs[n - 3] == k(1) && runs[n - 2] + runs[n - 1] == k(2)) {
      ++runs[n - 1];
    } else {
      runs.insert(runs.end(), {k(0), k(1), k(2), 1});
    }
  }
  return runs;
}

// One bit per occupied voxel, set for the terrain ones; empty when a terrain voxel is not
// occupied (not a map this file can hold).
std::vector<uint8_t> terrain_bits(const VoxelMap& map) {
  std::vector<uint8_t> bits((map.occupied.size() + 7) / 8, 0);
  size_t i = 0;
  for (const VoxelKey& t : map.terrain) {
    while (i < map.occupied.size() && map.occupied[i] != t) ++i;
    if (i == map.occupied.size()) return {};
    bits[i / 8] |= static_cast<uint8_t>(1u << (i % 8));
    ++i;
  }
  return bits;
}

std::optional<VoxelMap> read_entry(const fs::path& path, const WorldCacheKey& key,
                                   double resolution_m) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Header h;
  in.read(reinterpret_cast<char*>(&h), sizeof(h));
  std::error_code ec;
  const uintmax_t file_bytes = fs::file_size(path, ec);
  if (!in || h.magic != kMagic || h.name_hash != key.name_hash || h.check_hash != key.check_hash ||
      h.content_bytes != key.content_bytes ||
      std::memcmp(&h.resolution_m, &resolution_m, sizeof(double)) != 0 || ec ||
      h.runs > h.occupied || file_bytes != entry_bytes(h)) {
    return std::nullopt;
  }
  std::vector<int32_t> runs(4 * h.runs);
  std::vector<uint8_t> bits((h.occupied + 7) / 8);
  in.read(reinterpret_cast<char*>(runs.data()), static_cast<std::streamsize>(runs.size() * 4));
  in.read(reinterpret_cast<char*>(bits.data()), static_cast<std::streamsize>(bits.size()));
  if (!in) return std::nullopt;
  VoxelMap map;
  map.resolution_m = h.resolution_m;
  map.occupied.reserve(h.occupied);
  for (size_t r = 0; r < h.runs; ++r) {
    const int32_t* run = &runs[4 * r];
    if (run[3] < 1 || map.occupied.size() + run[3] > h.occupied) return std::nullopt;
    for (int32_t z = 0; z < run[3]; ++z) map.occupied.emplace_back(run[0], run[1], run[2] + z);
  }
  if (map.occupied.size() != h.occupied) return std::nullopt;
  for (size_t i = 0; i < map.occupied.size(); ++i) {
    if (bits[i / 8] & (1u << (i % 8))) map.terrain.push_back(map.occupied[i]);
  }
  if (map.terrain.size() != h.terrain) return std::nullopt;
  return map;
}

void write_entry(const fs::path& path, const WorldCacheKey& key, const VoxelMap& map) {
  const std::vector<uint8_t> bits = terrain_bits(map);
  if (bits.empty() && !map.occupied.empty()) return;
  const std::vector<int32_t> runs = runs_of(map.occupied);
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.string() + ".tmp." + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    Header h;
    h.name_hash = key.name_hash;
    h.check_hash = key.check_hash;
    h.content_bytes = key.content_bytes;
    h.resolution_m = map.resolution_m;
    h.occupied = map.occupied.size();
    h.runs = runs.size() / 4;
    h.terrain = map.terrain.size();
    out.write(reinterpret_cast<const char*>(&h), sizeof(h));
    out.write(reinterpret_cast<const char*>(runs.data()),
              static_cast<std::streamsize>(runs.size() * 4));
    out.write(reinterpret_cast<const char*>(bits.data()),
              static_cast<std::streamsize>(bits.size()));
    out.flush();
    if (out) {
      out.close();
      fs::rename(tmp, path, ec);
      if (!ec) return;
    }
  }
  fs::remove(tmp, ec);
  spdlog::warn("world cache: {} not written (the trial goes on without it)", path.string());
}

// An exclusive flock on <entry>.lock for the life of the object; not held (and not waited
// for) when the lock file cannot be opened.
class EntryLock {
 public:
  explicit EntryLock(const fs::path& entry) {
    std::error_code ec;
    fs::create_directories(entry.parent_path(), ec);
    fd_ = open((entry.string() + ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ >= 0 && flock(fd_, LOCK_EX) != 0) {
      close(fd_);
      fd_ = -1;
    }
  }
  ~EntryLock() {
    if (fd_ >= 0) close(fd_);  // releases the lock
  }
  EntryLock(const EntryLock&) = delete;
  EntryLock& operator=(const EntryLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace

WorldCacheKey oracle_map_key(const std::vector<TriangleMesh>& meshes, double resolution_m) {
  ContentHash h;
  h.text("oracle_voxel_map v1");
  h.value(resolution_m);
  h.value(static_cast<uint64_t>(meshes.size()));
  for (const TriangleMesh& mesh : meshes) {
    h.text(mesh.name);
    h.text(mesh.category);
    h.value(static_cast<uint64_t>(mesh.vertices.size()));
    for (const Eigen::Vector3d& v : mesh.vertices) h.bytes(v.data(), 3 * sizeof(double));
    h.value(static_cast<uint64_t>(mesh.triangles.size()));
    for (const Eigen::Vector3i& t : mesh.triangles) h.bytes(t.data(), 3 * sizeof(int));
  }
  return h.key();
}

VoxelMap cached_oracle_voxel_map(const std::vector<TriangleMesh>& meshes, double resolution_m,
                                 const std::string& cache_dir, WorldCacheUse* use) {
  if (use != nullptr) *use = WorldCacheUse::kNone;
  if (cache_dir.empty()) return oracle_voxel_map(meshes, resolution_m);
  const WorldCacheKey key = oracle_map_key(meshes, resolution_m);
  const fs::path path = entry_path(cache_dir, key);
  if (std::optional<VoxelMap> cached = read_entry(path, key, resolution_m)) {
    if (use != nullptr) *use = WorldCacheUse::kRead;
    return std::move(*cached);
  }
  // Trials of the same scene often start together: one builds while the others wait for its
  // entry rather than build the same map beside it.
  const EntryLock lock(path);
  if (lock.held()) {
    if (std::optional<VoxelMap> cached = read_entry(path, key, resolution_m)) {
      if (use != nullptr) *use = WorldCacheUse::kRead;
      return std::move(*cached);
    }
  }
  VoxelMap map = oracle_voxel_map(meshes, resolution_m);
  write_entry(path, key, map);
  if (use != nullptr) *use = WorldCacheUse::kBuilt;
  return map;
}

}  // namespace backhoe
