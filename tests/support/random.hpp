// Seeded random inputs for the host suites, replayable from the environment:
//
//   CONTOUR_SEED   the seed of every random test (default 20261213)
//   CONTOUR_CASES  the number of cases of every seeded random loop; when unset each
//                  test uses its own default (stated at the call site)
//
//   CONTOUR_SEED=123 CONTOUR_CASES=100000 ./build/host/tests/test_kinematics
//
// Every stream is derived from (seed, stream id) so two tests never share draws, and
// every draw is made in double and then rounded to the scalar under test, so float and
// double runs of one seed see the same configurations (to float rounding).
#pragma once

#include <doctest/doctest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <sstream>
#include <string>

namespace contour::test {

inline constexpr std::uint64_t default_seed = 20261213;

// CONTOUR_SEED, or the fixed default.
inline std::uint64_t seed() {
  const char* text = std::getenv("CONTOUR_SEED");
  if (text == nullptr || *text == '\0') return default_seed;
  char* end = nullptr;
  const unsigned long long value = std::strtoull(text, &end, 0);
  REQUIRE_MESSAGE(end != nullptr, "CONTOUR_SEED is not a number: ", text);
  REQUIRE_MESSAGE(*end == '\0', "CONTOUR_SEED is not a number: ", text);
  return static_cast<std::uint64_t>(value);
}

// CONTOUR_CASES, or `default_count` when it is unset.
inline int cases(int default_count) {
  const char* text = std::getenv("CONTOUR_CASES");
  if (text == nullptr || *text == '\0') return default_count;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  REQUIRE_MESSAGE(*end == '\0', "CONTOUR_CASES is not a number: ", text);
  REQUIRE_MESSAGE(value > 0, "CONTOUR_CASES must be positive: ", text);
  REQUIRE_MESSAGE(value <= 100000000L, "CONTOUR_CASES is too large: ", text);
  return static_cast<int>(value);
}

// Full-precision text of a matrix or vector, for INFO/CAPTURE of a failing case.
template <typename Derived>
std::string str(const Eigen::DenseBase<Derived>& m) {
  std::ostringstream out;
  out.precision(std::numeric_limits<typename Derived::Scalar>::max_digits10);
  out << '[';
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    if (r > 0) out << "; ";
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (c > 0) out << ", ";
      out << static_cast<double>(m(r, c));
    }
  }
  out << ']';
  return out.str();
}

template <typename S>
std::string str(const Eigen::Quaternion<S>& q) {
  return "quaternion (x, y, z, w) " + str(q.coeffs().transpose());
}

class Rng {
 public:
  // `stream` separates the draws of different tests under one seed.
  explicit Rng(std::uint64_t stream_id) : seed_(seed()) {
    std::seed_seq seq{static_cast<std::uint32_t>(seed_), static_cast<std::uint32_t>(seed_ >> 32),
                      static_cast<std::uint32_t>(stream_id),
                      static_cast<std::uint32_t>(stream_id >> 32)};
    engine_.seed(seq);
  }

  [[nodiscard]] std::uint64_t seed_value() const { return seed_; }

  // Uniform in [lo, hi], drawn in double, rounded to S.
  template <typename S = double>
  S uniform(double lo, double hi) {
    std::uniform_real_distribution<double> dist(lo, hi);
    return static_cast<S>(dist(engine_));
  }

  // 10^uniform(log10 lo, log10 hi): spreads cases evenly over decades.
  template <typename S = double>
  S log_uniform(double lo, double hi) {
    return static_cast<S>(std::pow(10.0, uniform(std::log10(lo), std::log10(hi))));
  }

  int integer(int lo, int hi) {
    std::uniform_int_distribution<int> dist(lo, hi);
    return dist(engine_);
  }

  // Uniformly distributed unit vector.
  template <typename S = double>
  Eigen::Matrix<S, 3, 1> unit_vector() {
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Vector3d v;
    do {
      v = Eigen::Vector3d(n(engine_), n(engine_), n(engine_));
    } while (v.norm() < 1e-3);
    return (v / v.norm()).cast<S>();
  }

  // Uniformly distributed unit quaternion (Haar measure), w of either sign.
  template <typename S = double>
  Eigen::Quaternion<S> quaternion() {
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Vector4d v;
    do {
      v = Eigen::Vector4d(n(engine_), n(engine_), n(engine_), n(engine_));
    } while (v.norm() < 1e-3);
    v /= v.norm();
    Eigen::Quaternion<S> q(static_cast<S>(v[0]), static_cast<S>(v[1]), static_cast<S>(v[2]),
                           static_cast<S>(v[3]));
    q.normalize();
    return q;
  }

  // Uniformly distributed rotation matrix, built by Eigen from a random quaternion
  // (independent of the code under test).
  template <typename S = double>
  Eigen::Matrix<S, 3, 3> rotation() {
    return quaternion<S>().toRotationMatrix();
  }

 private:
  std::uint64_t seed_;
  std::mt19937_64 engine_;
};

}  // namespace contour::test

// Print the seed and case count of a random test once, and attach them to every
// failure of the enclosing scope.
#define CONTOUR_RANDOM_INFO(rng, count)                                                   \
  MESSAGE("CONTOUR_SEED=", (rng).seed_value(), " cases=", (count));                       \
  INFO("replay with CONTOUR_SEED=", (rng).seed_value(), " CONTOUR_CASES=", (count))
