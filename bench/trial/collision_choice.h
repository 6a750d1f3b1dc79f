#pragma once
/// @file
/// What a trial plans on: the collision backend and where a map backend's map comes from. Enums
/// inside; their text ("exact", "fast-exact", "oracle", ...) only where a user writes or reads
/// them: the `run` flags, experiment files, trial.json and result.json.
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace backhoe {

enum class CollisionBackend {
  kExact,      ///< FCL on the scene meshes (no map)
  kFast,       ///< spheres against a distance field of the map
  kFastExact,  ///< the fast checker on the oracle map, confirmed by the exact scene
  kOctree,     ///< fcl::OcTree of the map
};

enum class MapSource {
  kOracle,     ///< voxelised from the scene
  kPerceived,  ///< the sensor rig through the perception pipeline
};

/// Where the task's phase goals and via points come from (`run --goals`).
enum class GoalSource {
  kScene,      ///< the scene file's anchors (the truck, pile and trench poses it declares)
  kPerceived,  ///< the semantics found in the perceived map (core/perception/semantics.h)
};

namespace collision_choice_internal {
inline constexpr std::array<std::pair<CollisionBackend, std::string_view>, 4> kBackends{{
    {CollisionBackend::kExact, "exact"},
    {CollisionBackend::kFast, "fast"},
    {CollisionBackend::kFastExact, "fast-exact"},
    {CollisionBackend::kOctree, "octree"},
}};
inline constexpr std::array<std::pair<MapSource, std::string_view>, 2> kMapSources{{
    {MapSource::kOracle, "oracle"},
    {MapSource::kPerceived, "perceived"},
}};
inline constexpr std::array<std::pair<GoalSource, std::string_view>, 2> kGoalSources{{
    {GoalSource::kScene, "scene"},
    {GoalSource::kPerceived, "perceived"},
}};
}  // namespace collision_choice_internal

inline std::string to_text(CollisionBackend b) {
  for (const auto& [value, text] : collision_choice_internal::kBackends) {
    if (value == b) return std::string(text);
  }
  return "?";
}

inline std::string to_text(MapSource m) {
  for (const auto& [value, text] : collision_choice_internal::kMapSources) {
    if (value == m) return std::string(text);
  }
  return "?";
}

inline std::string to_text(GoalSource g) {
  for (const auto& [value, text] : collision_choice_internal::kGoalSources) {
    if (value == g) return std::string(text);
  }
  return "?";
}

/// The backend named `text`; nullopt for another text (the caller names the key and the
/// expected values in its error).
inline std::optional<CollisionBackend> backend_from_text(std::string_view text) {
  for (const auto& [value, name] : collision_choice_internal::kBackends) {
    if (name == text) return value;
  }
  return std::nullopt;
}

inline std::optional<MapSource> map_source_from_text(std::string_view text) {
  for (const auto& [value, name] : collision_choice_internal::kMapSources) {
    if (name == text) return value;
  }
  return std::nullopt;
}

inline std::optional<GoalSource> goal_source_from_text(std::string_view text) {
  for (const auto& [value, name] : collision_choice_internal::kGoalSources) {
    if (name == text) return value;
  }
  return std::nullopt;
}

/// Whether the backend plans on a map (every backend but kExact).
inline bool uses_map(CollisionBackend b) { return b != CollisionBackend::kExact; }

}  // namespace backhoe
