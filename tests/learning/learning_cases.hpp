// Shared by the learning suites: the paper cases with q_d, buffer spans, and the
// pose-offset plant (see test_learning.cpp's file comment).
#pragma once

#include <contour/compact_log.hpp>
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

namespace {

using namespace contour;
constexpr double pi = 3.14159265358979323846;
constexpr std::int32_t capacity = 6000;

template <typename S> constexpr bool is_double = std::is_same<S, double>::value;
template <typename S> std::string precision() { return is_double<S> ? "double" : "float"; }
template <typename S> using V6 = Vec6<S>;

template <typename S>
struct Case {
  SampledReference<S, capacity> ref;
  std::vector<V6<S>> q_d;
  SerialChain<S, 6> model = racer3::model<S>();
  std::string name;
};

template <typename S>
Pose<S> reference_pose(const ReferenceView<S>& ref, std::int32_t k) {
  Pose<S> p;
  p.position = ref.sample_position(k);
  p.rotation = ref.sample_orientation(k).toRotationMatrix();
  return p;
}

// Case 1 (which = 1) or Case 2 at `rate`, with q_d by IK warm-started along the path
// from a first-sample seed among the candidates of tests/reference/test_paper_cases.cpp.
template <typename S>
std::unique_ptr<Case<S>> make_case(int which, double rate) {
  auto c = std::make_unique<Case<S>>();
  const Status built = which == 1 ? paper::sample_reference(paper::Case1Ellipse<double>{}, static_cast<S>(rate), c->ref)
                                  : paper::sample_reference(paper::Case2Astroid<double>{}, static_cast<S>(rate), c->ref);
  REQUIRE(built.ok());
  c->name = which == 1 ? "Case 1 (ellipse)" : "Case 2 (astroid)";
  ChainData<S, 6> data;
  const double candidates[][6] = {{0, 0.5, -1.6, 0, -1.6, -3.1}, {0, 0.3, -0.5, 0, 1.0, 0},
                                  {0, 0.3, -0.5, 0, 0.8, 0},    {0, 0.2, -1.2, 0, 1.2, 0}};
  IkOptions<S> first;
  first.max_iterations = 300;
  JointVector<S, 6> q = JointVector<S, 6>::Zero();
  bool seeded = false;
  for (const auto& cand : candidates) {
    JointVector<S, 6> seed;
    for (int i = 0; i < 6; ++i) seed[i] = static_cast<S>(cand[i]);
    if (inverse_kinematics(c->model, data, reference_pose(c->ref, 0), seed, first, q).ok() && std::abs(q[4]) > S(0.1)) {
      seeded = true;
      break;
    }
  }
  REQUIRE(seeded);
  c->q_d.resize(static_cast<std::size_t>(c->ref.size()));
  for (std::int32_t k = 0; k < c->ref.size(); ++k) {
    JointVector<S, 6> next = q;
    REQUIRE(inverse_kinematics(c->model, data, reference_pose(c->ref, k), q, IkOptions<S>{}, next).ok());
    q = next;
    c->q_d[static_cast<std::size_t>(k)] = q;
  }
  return c;
}

template <typename S>
Span<const V6<S>> cspan(const std::vector<V6<S>>& v) {
  return Span<const V6<S>>(v.data(), static_cast<std::int32_t>(v.size()));
}
template <typename S>
Span<V6<S>> mspan(std::vector<V6<S>>& v) {
  return Span<V6<S>>(v.data(), static_cast<std::int32_t>(v.size()));
}

template <typename Ilc, typename S>
std::vector<V6<S>> joint_reference_copy(const Ilc& ilc) {
  const Span<const V6<S>> s = ilc.joint_reference();
  return std::vector<V6<S>>(s.begin(), s.end());
}

template <typename S>
bool bit_identical(const std::vector<V6<S>>& a, Span<const V6<S>> b) {
  return static_cast<std::int32_t>(a.size()) == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(V6<S>)) == 0;
}

// The pose-offset plant: q[k] = IK(F(S[k]) (+) D(t_k)), seeded at S[k].
template <typename S, typename Offset>
void pose_offset_plant(const Case<S>& c, Span<const V6<S>> s, const Offset& offset, std::vector<V6<S>>& log) {
  ChainData<S, 6> data;
  log.resize(static_cast<std::size_t>(s.size()));
  for (std::int32_t k = 0; k < s.size(); ++k) {
    REQUIRE(forward_kinematics(c.model, data, JointVector<S, 6>(s[k])).ok());
    Pose<S> displaced = data.tcp;
    Vec3<S> dp, dw;
    offset(static_cast<double>(c.ref.time(k)), dp, dw);
    displaced.position += dp;
    displaced.rotation = so3_exp(dw) * displaced.rotation;
    JointVector<S, 6> q = s[k];
    const Status st = inverse_kinematics(c.model, data, displaced, JointVector<S, 6>(s[k]), IkOptions<S>{}, q);
    REQUIRE_MESSAGE(st.ok(), "plant IK failed at sample ", k, ": ", std::string(st.message()));
    log[static_cast<std::size_t>(k)] = q;
  }
}

// A pass log in the compact format over a vector of codes (the servo's log, by hand).
using Codes = std::vector<Code16<6>>;

template <typename S>
CompactPassLog<S, 6> pass_log(Codes& codes, const V6<S>& lsb) {
  CompactPassLog<S, 6> log;
  log.codes = codes.data();
  log.size = static_cast<std::int32_t>(codes.size());
  log.lsb = lsb;
  return log;
}

}  // namespace
