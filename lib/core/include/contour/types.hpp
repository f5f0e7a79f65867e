// Fixed-size types over a Scalar template parameter: float on the Cortex-M4F target,
// double on the host. Nothing here has a dynamic size.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace contour {

template <typename S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S> using Vec6 = Eigen::Matrix<S, 6, 1>;
template <typename S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S> using Mat6 = Eigen::Matrix<S, 6, 6>;
template <typename S> using Quat = Eigen::Quaternion<S>;
template <typename S, int Dof> using JointVector = Eigen::Matrix<S, Dof, 1>;
// The geometric Jacobian: rows 0-2 linear velocity, rows 3-5 angular velocity, both
// in the base frame; one column per joint.
template <typename S, int Dof> using Jacobian = Eigen::Matrix<S, 6, Dof>;

// A rigid transform as rotation and translation, composed without 4x4 products.
template <typename S>
struct Pose {
  Mat3<S> rotation = Mat3<S>::Identity();
  Vec3<S> position = Vec3<S>::Zero();

  [[nodiscard]] static Pose identity() { return Pose{}; }

  // this * other. Where other's rotation is the identity (a tool parallel to the
  // flange, the usual spindle) the rotation product is skipped: its every entry would be
  // this rotation's own, exactly.
  [[nodiscard]] Pose compose(const Pose& other) const {
    Pose out;
    if (other.rotation == Mat3<S>::Identity()) {
      out.rotation = rotation;
    } else {
      out.rotation.noalias() = rotation * other.rotation;
    }
    out.position.noalias() = rotation * other.position;
    out.position += position;
    return out;
  }
  [[nodiscard]] Vec3<S> apply(const Vec3<S>& point) const { return rotation * point + position; }
};

template <typename S>
[[nodiscard]] inline bool all_finite(const S* values, int count, int* first_bad = nullptr) {
  for (int i = 0; i < count; ++i) {
    if (!std::isfinite(values[i])) {
      if (first_bad != nullptr) *first_bad = i;
      return false;
    }
  }
  return true;
}

// x - x is +0 for every finite x and NaN for an infinity or a NaN, so one sum answers
// for all the entries without a branch each; the loop after it only names the first
// bad one. (Under -ffinite-math-only the compiler may fold x - x to 0: the library is
// built with IEEE semantics, as its range reductions need too.)
template <typename Derived>
[[nodiscard]] inline bool all_finite(const Eigen::MatrixBase<Derived>& m, int* first_bad = nullptr) {
  using Scalar = typename Derived::Scalar;
  if ((m.array() - m.array()).sum() == Scalar(0)) return true;
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    if (!std::isfinite(m(i))) {
      if (first_bad != nullptr) *first_bad = static_cast<int>(i);
      return false;
    }
  }
  return true;
}

// x = hi + lo exactly, with hi in S (the S nearest x, ties and subnormals aside) and lo
// in P: how a position given in double keeps its digits in a float reference
// (reference.hpp). When P carries more digits than S, hi comes from Veltkamp's split,
// t = (2^(dP - dS) + 1) x, h = t - (t - x), exact in P. The obvious hi = S(x),
// lo = x - P(hi) is the same in exact arithmetic, but GCC 12.2's SLP vectorizer
// (x86-64, -O2) folds the narrowing-widening pair P(S(x)) to x in two lanes of a
// 3-vector, so lo came out 0 there (tests/reference/test_reference_errors.cpp, "fixed:
// push_back keeps..."). Where t overflows (|x| > max / 2^(dP - dS)), hi = S(x), which
// the callers' finiteness checks then judge.
template <typename S, typename P>
inline void split_to(const Vec3<P>& x, Vec3<S>& hi, Vec3<P>& lo) {
  constexpr int extra = std::numeric_limits<P>::digits - std::numeric_limits<S>::digits;
  if constexpr (extra <= 0) {
    hi = x.template cast<S>();
    lo = x - hi.template cast<P>();  // S holds every P: hi == x, lo == 0
  } else {
    static_assert(extra < 63, "split_to: P has too many more digits than S");
    const P c = static_cast<P>((std::uint64_t(1) << extra) + 1);
    for (int i = 0; i < 3; ++i) {
      const P t = c * x[i];
      const P h = std::isfinite(t) ? t - (t - x[i]) : x[i];
      hi[i] = static_cast<S>(h);                // exact: h has dS digits
      lo[i] = x[i] - static_cast<P>(hi[i]);     // the pair folded or not: P(S(h)) == h
    }
  }
}

template <typename S> constexpr S pi_v = S(3.14159265358979323846264338327950288);

namespace detail {
template <typename S> struct SinCosRange;
template <> struct SinCosRange<float> { static constexpr float value = 8192.0f; };
template <> struct SinCosRange<double> { static constexpr double value = 1048576.0; };

// The bits of x as a To of the same size (std::bit_cast of C++20).
template <typename To, typename From>
[[nodiscard, gnu::always_inline]] inline To bit_copy(From x) {
  static_assert(sizeof(To) == sizeof(From), "bit_copy: sizes differ");
  To to;
  std::memcpy(&to, &x, sizeof(to));
  return to;
}

// The polynomial path for |x| within the range (the callers check it): the reduced
// argument's sine and cosine and the quadrant k mod 4.
template <typename S>
struct SinCosParts {
  S sr, cr;
  std::uint32_t quadrant;
};

[[nodiscard, gnu::always_inline]] inline SinCosParts<float> sin_cos_parts(float x) {
  const std::int32_t k = static_cast<std::int32_t>(x * 0.636619772f + (x >= 0.0f ? 0.5f : -0.5f));
  const float kf = static_cast<float>(k);
  const float r = ((x - kf * 1.5703125f) - kf * 4.837512969970703125e-4f) - kf * 7.549790126404332e-8f;
  const float r2 = r * r;
  const float sr = r + r * r2 * (-1.6666654611e-1f + r2 * (8.3321608736e-3f + r2 * -1.9515295891e-4f));
  const float cr = 1.0f - 0.5f * r2 +
                   r2 * r2 * (4.166664568298827e-2f + r2 * (-1.388731625493765e-3f + r2 * 2.443315711809948e-5f));
  return {sr, cr, static_cast<std::uint32_t>(k) & 3u};
}

[[nodiscard, gnu::always_inline]] inline SinCosParts<double> sin_cos_parts(double x) {
  const std::int32_t ki = static_cast<std::int32_t>(x * 0.63661977236758134308 + (x >= 0.0 ? 0.5 : -0.5));
  const double k = static_cast<double>(ki);
  const double r = ((x - k * 1.57079632673412561417e+00) - k * 6.07710050630396597660e-11) - k * 2.02226624879595063154e-21;
  const double z = r * r;
  const double sr =
      r + r * z * (-1.66666666666666307295e-1 +
                   z * (8.33333333332211858878e-3 +
                        z * (-1.98412698295895385996e-4 +
                             z * (2.75573136213857245213e-6 + z * (-2.50507477628578072866e-8 + z * 1.58962301576546568060e-10)))));
  const double cr =
      1.0 - 0.5 * z +
      z * z * (4.16666666666665929218e-2 +
               z * (-1.38888888888730564116e-3 +
                    z * (2.48015872888517045348e-5 +
                         z * (-2.75573141792967388112e-7 + z * (2.08757008419747316778e-9 + z * -1.13585365213876817300e-11)))));
  return {sr, cr, static_cast<std::uint32_t>(ki) & 3u};
}

// The quadrant by a switch: k odd swaps the pair, k = 2, 3 negate sin, k = 1, 2 cos.
// sin(+-0) is x itself (the polynomial's -0 + +0 would be +0).
template <typename S>
[[gnu::always_inline]] inline void sin_cos_quadrant(S x, const SinCosParts<S>& p, S& s, S& c) {
  switch (p.quadrant) {
    case 0u: s = p.sr; c = p.cr; break;
    case 1u: s = p.cr; c = -p.sr; break;
    case 2u: s = -p.sr; c = -p.cr; break;
    default: s = -p.cr; c = p.sr; break;
  }
  if (x == S(0)) s = x;
}

// The same by bit operations on the values, without a branch (lanes that vectorize):
// the swap by masks, the negations by the sign bit (bit 1 of k, and of k + 1).
template <typename S>
[[gnu::always_inline]] inline void sin_cos_quadrant_lanes(S x, const SinCosParts<S>& p, S& s, S& c) {
  using U = typename std::conditional<sizeof(S) == 8, std::uint64_t, std::uint32_t>::type;
  constexpr int sign_shift = static_cast<int>(8 * sizeof(S)) - 2;
  const U q = static_cast<U>(p.quadrant);
  const U swap = U(0) - (q & U(1));
  const U sb = bit_copy<U>(p.sr), cb = bit_copy<U>(p.cr);
  const S sv = bit_copy<S>(static_cast<U>(((sb & ~swap) | (cb & swap)) ^ ((q & U(2)) << sign_shift)));
  c = bit_copy<S>(static_cast<U>(((cb & ~swap) | (sb & swap)) ^ (((q + U(1)) & U(2)) << sign_shift)));
  s = x == S(0) ? x : sv;
}
}  // namespace detail

// sin x and cos x of one angle (rad), as the kinematics and dynamics need them per joint:
// one reduction x = k pi/2 + r, |r| <= pi/4 (Cody-Waite), the minimax polynomials of
// Cephes' sin and cos (sinf and cosf in float) on [-pi/4, pi/4], and the quadrant
// k mod 4.
//   float (the Cortex-M4F's type, where newlib's sinf and cosf each reduce the argument
// on their own): pi/2 in three parts, the first two with 8 and 11 significant bits so
// that k times each is exact for |k| < 2^13 (|x| <= 8192). double (the host's and the
// Cortex-M7's): pi/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_2t), the first two
// of 33 bits, exact times k for |k| < 2^20 (|x| <= 2^20), so r keeps its digits next to
// a multiple of pi/2 too. k by an integer conversion in both, which no reassociation of
// the arithmetic (-ffast-math) can undo. Within 2 ulp of the value for |x| <= 4 (also
// next to the multiples of pi/2) and 2 ulp of 1 over the range (tests/test_rotation.cpp,
// against long double); beyond it, and for NaN and infinities, std::sin and std::cos.
// sin(-0) = -0.
// Other scalar types: the standard library's. Always inlined: on the Cortex-M4F a call
// from the kinematics' loops spills more than the code costs.
template <typename S>
[[gnu::always_inline]] inline void sin_cos(S x, S& s, S& c) {
  if constexpr (std::is_same<S, float>::value || std::is_same<S, double>::value) {
    // The range test as the exception, not the polynomial under `if (in range)`: GCC
    // then lays the polynomial out as the straight path (on the M4F forward kinematics
    // took 139 counts the other way, 133 this way).
    if (!(std::abs(x) <= detail::SinCosRange<S>::value)) {  // true for NaN
      s = std::sin(x);
      c = std::cos(x);
      return;
    }
    detail::sin_cos_quadrant(x, detail::sin_cos_parts(x), s, c);
  } else {
    s = std::sin(x);
    c = std::cos(x);
  }
}

// sin_cos of N angles at once, each lane's bits those of sin_cos. On a machine with
// vector registers (x86-64's SSE2, Arm's NEON), where every angle is within the range,
// the lanes run without a branch between them and the compiler (GCC at -O3) vectorizes what the
// joints of a chain compute one after another; elsewhere (the Cortex-M4F and M7, whose
// FPUs are scalar and where a switch costs fewer instructions than the masks) and for
// angles out of range, each lane is sin_cos.
#if defined(__SSE2__) || defined(__ARM_NEON)
inline constexpr bool sin_cos_lanes = true;
#else
inline constexpr bool sin_cos_lanes = false;
#endif

template <typename S, int N>
inline void sin_cos_batch(const S (&x)[N], S (&s)[N], S (&c)[N]) {
  if constexpr (sin_cos_lanes && (std::is_same<S, float>::value || std::is_same<S, double>::value)) {
    bool all_in_range = true;
    for (int i = 0; i < N; ++i) all_in_range = all_in_range && std::abs(x[i]) <= detail::SinCosRange<S>::value;
    if (all_in_range) {
      for (int i = 0; i < N; ++i) detail::sin_cos_quadrant_lanes(x[i], detail::sin_cos_parts(x[i]), s[i], c[i]);
      return;
    }
  }
  for (int i = 0; i < N; ++i) sin_cos(x[i], s[i], c[i]);
}

// atan2(y, x) in [-pi, pi] (-pi for y = -0, x < 0, as std::atan2), as the inverse
// kinematics and the angle extractions need it: the quotient t = min(|x|, |y|) /
// max(|x|, |y|) in [0, 1], atan t by Cephes' minimax forms (double: its atan.c's
// rational form on [0, 0.66] and atan t = pi/4 + atan((t - 1) / (t + 1)) above; float:
// atanf.c's polynomial on [0, tan(pi/8)] and the same reflection above), then the
// octant: pi/2 - atan t where |y| > |x|, pi - that where x < 0, and the sign of y. pi/4,
// pi/2 and pi carry their rounding's remainder. Within 2 ulp of the value in double and
// 3 ulp in float over every quadrant and scale (tests/test_rotation.cpp, against long
// double), without the libraries' extra precision (glibc's atan2, newlib's atan2f on
// the Cortex-M4F). Zeros keep the sign of y; both arguments zero, infinities and NaN go
// to std::atan2.
namespace detail {

// atan t for t in [0, 1].
[[nodiscard]] inline double atan_unit(double t) {
  double base = 0.0, extra = 0.0;
  if (t > 0.66) {
    base = 7.85398163397448309616e-1;  // pi/4 rounded down; extra is the rest
    extra = 3.061616997868382943065e-17;
    t = (t - 1.0) / (t + 1.0);
  }
  const double z = t * t;
  const double p =
      z * ((((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z -
            1.228866684490136173410e2) * z - 6.485021904942025371773e1) /
      (((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z +
        4.853903996359136964868e2) * z + 1.945506571482613964425e2);
  return base + (t * p + extra + t);
}

[[nodiscard]] inline float atan_unit(float t) {
  float base = 0.0f, extra = 0.0f;
  if (t > 0.414213562373095f) {
    base = 0.785398185f;  // pi/4 rounded up; extra is the rest
    extra = -2.18556941e-8f;
    t = (t - 1.0f) / (t + 1.0f);
  }
  const float z = t * t;
  return base + (((((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) *
                      z * t + extra) + t);
}

template <typename S> struct HalfPi;
template <> struct HalfPi<double> {
  static constexpr double hi = 1.57079632679489661923, lo = 6.123233995736765886130e-17;
};
template <> struct HalfPi<float> {
  static constexpr float hi = 1.57079637f, lo = -4.37113883e-8f;
};

}  // namespace detail

template <typename S>
[[nodiscard]] inline S arctan2(S y, S x) {
  const S ay = std::abs(y), ax = std::abs(x);
  if (!(ax <= std::numeric_limits<S>::max() && ay <= std::numeric_limits<S>::max()) || (ax == S(0) && ay == S(0))) {
    return std::atan2(y, x);
  }
  using half_pi = detail::HalfPi<S>;
  S a;
  if (ay <= ax) {
    a = detail::atan_unit(ay / ax);
  } else {
    a = (half_pi::hi - detail::atan_unit(ax / ay)) + half_pi::lo;
  }
  if (x < S(0)) a = (S(2) * half_pi::hi - a) + S(2) * half_pi::lo;
  return std::signbit(y) ? -a : a;
}

}  // namespace contour
