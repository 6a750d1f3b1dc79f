#include "bench/trial/world_cache.h"

#include <spdlog/spdlog.h>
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

constexpr std::array<char, 8> kMagic = {'B', 'H', 'O', 'R', 'A', 'C', 'L', '1'};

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

struct Header {
  std::array<char, 8> magic = kMagic;
  uint64_t name_hash = 0, check_hash = 0, content_bytes = 0;
  double resolution_m = 0.0;
  uint64_t occupied = 0, terrain = 0;
};

fs::path entry_path(const std::string& cache_dir, const WorldCacheKey& key) {
  std::ostringstream name;
  name << "oracle-" << std::hex << std::setw(16) << std::setfill('0') << key.name_hash << ".map";
  return fs::path(cache_dir) / name.str();
}

bool read_keys(std::ifstream& in, uint64_t n, std::vector<VoxelKey>* keys) {
  std::vector<int32_t> raw(3 * n);
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 4));
  if (!in) return false;
  keys->resize(n);
  for (uint64_t i = 0; i < n; ++i)
    (*keys)[i] = VoxelKey(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]);
  return true;
}

void write_keys(std::ofstream& out, const std::vector<VoxelKey>& keys) {
  std::vector<int32_t> raw;
  raw.reserve(3 * keys.size());
  for (const VoxelKey& k : keys) raw.insert(raw.end(), {k(0), k(1), k(2)});
  out.write(reinterpret_cast<const char*>(raw.data()),
            static_cast<std::streamsize>(raw.size() * 4));
}

std::optional<VoxelMap> read_entry(const fs::path& path, const WorldCacheKey& key,
                                   double resolution_m) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Header h;
  in.read(reinterpret_cast<char*>(&h), sizeof(h));
  const uint64_t expected_bytes = sizeof(Header) + 12 * (h.occupied + h.terrain);
  std::error_code ec;
  const uintmax_t file_bytes = fs::file_size(path, ec);
  if (!in || h.magic != kMagic || h.name_hash != key.name_hash || h.check_hash != key.check_hash ||
      h.content_bytes != key.content_bytes ||
      std::memcmp(&h.resolution_m, &resolution_m, sizeof(double)) != 0 || ec ||
      file_bytes != expected_bytes) {
    return std::nullopt;
  }
  VoxelMap map;
  map.resolution_m = h.resolution_m;
  if (!read_keys(in, h.occupied, &map.occupied) || !read_keys(in, h.terrain, &map.terrain)) {
    return std::nullopt;
  }
  return map;
}

void write_entry(const fs::path& path, const WorldCacheKey& key, const VoxelMap& map) {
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
    h.terrain = map.terrain.size();
    out.write(reinterpret_cast<const char*>(&h), sizeof(h));
    write_keys(out, map.occupied);
    write_keys(out, map.terrain);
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
  VoxelMap map = oracle_voxel_map(meshes, resolution_m);
  write_entry(path, key, map);
  if (use != nullptr) *use = WorldCacheUse::kBuilt;
  return map;
}

}  // namespace backhoe
