#pragma once
/// @file
/// Seed derivation: every random source of a trial (scene perturbation, sensor noise, planner
/// RNG, demonstration noise) draws from derive_seed(trial_seed, "<purpose>"), so one logged seed
/// reproduces the whole trial and streams for different purposes are independent.
#include <cstdint>
#include <string_view>

namespace backhoe {

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// A seed for one purpose of a trial: the trial seed mixed with the FNV-1a hash of `purpose`.
inline uint64_t derive_seed(uint64_t trial_seed, std::string_view purpose) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : purpose) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return splitmix64(trial_seed ^ splitmix64(h));
}

}  // namespace backhoe
