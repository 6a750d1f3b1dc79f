#pragma once
/// @file
/// The unknown-space policies of a perceived map (`run --unknown`, an experiment's `unknown:`):
/// the enum and its text only, header-only so the option plumbing needs no perception library.
/// What each does: core/perception/unknown_space.h and core/perception/README.md.
#include <optional>
#include <string>
#include <string_view>

namespace backhoe {

enum class UnknownPolicy {
  kFree,      ///< unknown is free (the map as the sensors left it)
  kOccupied,  ///< unknown cells of the arm's reach are obstacles
  kNearArm,   ///< only those in the task's swing sector
};

/// "free", "occupied", "near-arm".
inline std::string to_text(UnknownPolicy policy) {
  switch (policy) {
    case UnknownPolicy::kFree:
      return "free";
    case UnknownPolicy::kOccupied:
      return "occupied";
    case UnknownPolicy::kNearArm:
      return "near-arm";
  }
  return "?";
}

/// The policy named `text`; nullopt for another text (the caller names its key and the values).
inline std::optional<UnknownPolicy> unknown_policy_from_text(std::string_view text) {
  for (UnknownPolicy p :
       {UnknownPolicy::kFree, UnknownPolicy::kOccupied, UnknownPolicy::kNearArm}) {
    if (to_text(p) == text) return p;
  }
  return std::nullopt;
}

}  // namespace backhoe
