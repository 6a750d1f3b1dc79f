#pragma once
/// @file
/// Sine and cosine of several angles at once in float, for the fast checker's packet forward
/// kinematics: a loop over the lanes with no call in it, so the compiler vectorises it (libm's
/// sincosf is a call per angle, a third of a single configuration's FK).
///
/// Cody-Waite reduction by pi/2 (the constant in three parts, cephes' DP1..DP3, so the reduced
/// argument is exact to float rounding for |x| up to ~8000 rad) and cephes' minimax polynomials
/// on [-pi/4, pi/4]. The error is at most kSinCosMaxError (checked over [-20, 20] rad by
/// tests/collision/backends_test), which the checker adds to its padding.
#include <cmath>

namespace backhoe {

/// Largest |error| of sincos_lanes() against the exact sine and cosine of the float argument,
/// for |x| <= 1000 rad (a few float ulps of 1).
inline constexpr float kSinCosMaxError = 4e-7f;

/// s[l] = sin(x[l]), c[l] = cos(x[l]) for l in [0, n).
inline void sincos_lanes(const float* x, float* s, float* c, int n) {
  constexpr float kTwoOverPi = 0.636619772367581343f;
  constexpr float kDp1 = 1.5703125f;                // pi/2 in three parts, the first two exact
  constexpr float kDp2 = 4.837512969970703125e-4f;  // in float so j * kDp1, j * kDp2 are exact
  constexpr float kDp3 = 7.54978995489188216e-8f;   // for |j| < 2^8 (and rounded beyond)
  for (int l = 0; l < n; ++l) {
    const float v = x[l] * kTwoOverPi;
    const int j = static_cast<int>(v + (v >= 0.0f ? 0.5f : -0.5f));  // nearest quadrant
    const float fj = static_cast<float>(j);
    const float y = ((x[l] - fj * kDp1) - fj * kDp2) - fj * kDp3;  // in [-pi/4, pi/4]
    const float z = y * y;
    const float sy =
        y + y * z * (-1.6666654611e-1f + z * (8.3321608736e-3f + z * -1.9515295891e-4f));
    const float cy =
        1.0f - 0.5f * z +
        z * z * (4.166664568298827e-2f + z * (-1.388731625493765e-3f + z * 2.443315711809948e-5f));
    const int quadrant = j & 3;
    const bool swap = (quadrant & 1) != 0;
    const float sv = swap ? cy : sy, cv = swap ? sy : cy;
    s[l] = (quadrant == 2 || quadrant == 3) ? -sv : sv;
    c[l] = (quadrant == 1 || quadrant == 2) ? -cv : cv;
  }
}

}  // namespace backhoe
