#include "core/perception/voxel_downsample.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace backhoe {

namespace {

// Sorts `index` (positions into `keys`) by key, stably: least significant digit first, 11 bits
// per pass, only as many passes as the largest key needs.
void radix_sort_by_key(const std::vector<uint64_t>& keys, uint64_t max_key,
                       std::vector<uint32_t>* index) {
  constexpr int kBits = 11;
  constexpr size_t kBuckets = size_t{1} << kBits;
  std::vector<uint32_t> tmp(index->size());
  std::vector<uint32_t> count(kBuckets);
  for (int shift = 0; shift < 64 && (max_key >> shift) != 0; shift += kBits) {
    std::fill(count.begin(), count.end(), 0u);
    for (uint32_t i : *index) ++count[(keys[i] >> shift) & (kBuckets - 1)];
    uint32_t sum = 0;
    for (uint32_t& c : count) {
      const uint32_t n = c;
      c = sum;
      sum += n;
    }
    for (uint32_t i : *index) tmp[count[(keys[i] >> shift) & (kBuckets - 1)]++] = i;
    index->swap(tmp);
  }
}

}  // namespace

std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points,
                                              float leaf_m) {
  std::vector<Eigen::Vector3f> out;
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::max());
  Eigen::Array3f hi = -lo;
  std::vector<uint32_t> index;
  index.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    lo = lo.min(points[i].array());
    hi = hi.max(points[i].array());
    index.push_back(static_cast<uint32_t>(i));
  }
  if (index.empty()) return out;
  // PCL's arithmetic: the inverse leaf in float, floor of the float product.
  const float inv = 1.0f / leaf_m;
  int64_t min_b[3], div[3];
  for (int a = 0; a < 3; ++a) {
    min_b[a] = static_cast<int64_t>(std::floor(lo[a] * inv));
    div[a] = static_cast<int64_t>(std::floor(hi[a] * inv)) - min_b[a] + 1;
  }
  const uint64_t mul_y = static_cast<uint64_t>(div[0]);
  const uint64_t mul_z = mul_y * static_cast<uint64_t>(div[1]);
  std::vector<uint64_t> keys(points.size(), 0);
  for (uint32_t i : index) {
    const Eigen::Vector3f& p = points[i];
    const auto ijk = [&](int a) {
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(p[a] * inv)) - min_b[a]);
    };
    keys[i] = ijk(0) + ijk(1) * mul_y + ijk(2) * mul_z;
  }
  const uint64_t max_key = static_cast<uint64_t>(div[0] - 1) +
                           static_cast<uint64_t>(div[1] - 1) * mul_y +
                           static_cast<uint64_t>(div[2] - 1) * mul_z;
  radix_sort_by_key(keys, max_key, &index);
  for (size_t first = 0; first < index.size();) {
    const uint64_t key = keys[index[first]];
    size_t last = first;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (; last < index.size() && keys[index[last]] == key; ++last) sum += points[index[last]];
    out.push_back(sum / static_cast<float>(last - first));
    first = last;
  }
  return out;
}

}  // namespace backhoe
