// The 6-DOF synchronized contouring error (paper Section III-A/B, eqs. 4-11) and the
// simpler estimates the baselines use, on a SampledReference.
//
// Sign convention. eps_p = r_p(t*) - p(t), the displacement that takes the TCP onto
// the contour, and the orientation error is the rotation R_o(t*) Theta(t)^T that takes
// the actual orientation onto the reference at t*: the inverse of eq. (4)'s
// dTheta = Theta R_o(t*)^T. Both are then corrections, the form eqs. (13)-(14) add to
// the reference (X + eps ~ F(q_d)); magnitudes, and so every performance index, are
// the same either way.
//
// Newton CEE (eqs. 6-10). For the actual position p at sample j, minimise
// J_c(t) = |r_p(t) - p|^2 / 2 from the initial guess t_j with
//     t_{k+1} = t_k - eta J_c'(t_k) / J_c''(t_k),
//     J_c' = (r_p - p)^T r_p',   J_c'' = (r_p - p)^T r_p'' + |r_p'|^2.
// Safeguard. The plain step is unsafe where J_c'' <= 0 (p beyond the centre of
// curvature, as at the ends of the Case 1 ellipse), where r_p' vanishes (the Case 2
// cusps), or where it would leave the search window. And a converged Newton step is
// only a local minimum. So every result is then checked over the window
// [t_j - window, t_j + window], by super-blocks of 256 segments and blocks of 16, each
// clipped to the window:
// - a block whose bounding sphere cannot hold a point closer than the best so far is
//   skipped;
// - a block on which J_c'' > 0 is proven from its speed and acceleration bounds
//   (BlockBound in reference.hpp) holds at most one minimum, where J_c' changes sign
//   from - to +: it is the Newton point if that lies in the block, else it is found by
//   bisecting the knots' J_c' and refining in that segment;
// - any other block (near the ellipse ends, the cusps, the window's edges) is searched
//   segment by segment, each pruned by its Bezier hull's box: sign changes of J_c'
//   on a sub-grid of each surviving segment are refined by Newton steps kept inside
//   their bracket (rtsafe).
// The neighbourhood follows the error, not only the clock. With d_w the distance of the
// window's closest point, the search goes on beyond each end of the window over at
// least
//     l = max(arc_min, arc_factor d_w)
// of arc length (chords of whole super-blocks summed until they reach l; a chord is
// never longer than its arc), skipped when the window's end point r_e is so far from p that
// no point within arc l of it can be closer: |p - r_e| - l >= d_w. On a closed
// reference (ReferenceView::closed(): the last sample is the first) an extension that
// reaches one end goes on from the other, across the seam. So a lagging arm
// that cuts a cusp or an ellipse end, whose nearest contour point lies on the other
// branch beyond the window, gets that point. What stays excluded is the contour beyond
// arc l of the window: it can hold a closer point only where the contour comes back
// within 2 d_w of itself after more than l of arc (a self-crossing, the other lobe of a
// figure eight, a later loop or a lead-in that retraces the contour), where the nearest
// point in space is not the one the motion is at.
// The closest of all is returned. It is the closest point of that neighbourhood
// provided no two local minima of the distance lie within a quarter of one segment of
// an uncertified block; the result says whether the plain Newton iteration already had
// it (outcome newton), the safeguard found it in the window (safeguarded) or beyond it
// (beyond_window).
#pragma once

#include "contour/reference.hpp"
#include "contour/rotation.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour {

template <typename S>
struct NewtonCeeOptions {
  S step_size = S(1);  // eta of eq. (9)
  // Converged when a step moves t by at most tolerance * dt.
  S tolerance = std::numeric_limits<S>::digits > 30 ? S(1e-10) : S(1e-5);
  std::int32_t max_iterations = 20;  // plain Newton iterations before the safeguard
  S window = S(0.05);  // s, half-width of the time window about t_j
  // The arc-length extension beyond each end of the window (see the top of the file):
  // max(arc_min, arc_factor d_w), d_w the distance of the window's closest point.
  // 0 and 0: the window only (the paper's local search, eq. 9, kept in a window).
  S arc_min = S(0.005);  // m
  S arc_factor = S(8);
};

enum class CeeOutcome : std::uint8_t {
  newton,         // the plain iteration of eq. (9) converged to the closest point
  safeguarded,    // the safeguard found the closest point (unsafe step or a closer minimum)
  reference_end,  // the closest point is the first or last point of the reference
  window_edge,    // the closest point lies on the edge of the window: the true one may be outside
  line,           // line approximation (C3)
  tracking,       // tracking error: the reference at the sample's own time (C2 evaluation)
  beyond_window,  // the safeguard found the closest point beyond the time window, in the arc extension
};

constexpr const char* name(CeeOutcome outcome) noexcept {
  switch (outcome) {
    case CeeOutcome::newton: return "newton";
    case CeeOutcome::safeguarded: return "safeguarded";
    case CeeOutcome::reference_end: return "reference end";
    case CeeOutcome::window_edge: return "window edge";
    case CeeOutcome::line: return "line";
    case CeeOutcome::tracking: return "tracking";
    case CeeOutcome::beyond_window: return "beyond window";
  }
  return "unknown";
}

template <typename S>
struct ContourError {
  Vec3<S> position = Vec3<S>::Zero();        // eps_p = r_p(t*) - p(t), m
  Mat3<S> rotation = Mat3<S>::Identity();    // R_o(t*) Theta(t)^T
  Vec3<S> angles = Vec3<S>::Zero();          // XYZ angles of `rotation`: [dphi, dtheta, dpsi], rad
  GridPoint<S> t_star{};                     // where on the reference
  CeeOutcome outcome = CeeOutcome::newton;
  std::uint8_t iterations = 0;               // plain Newton iterations used
};

namespace detail {

// J_c' and J_c'' with respect to tau (time derivatives scaled by dt and dt^2, which
// leaves the Newton step in tau equal to eq. (9)'s step in t divided by dt).
template <typename S>
struct DistanceDerivatives {
  S j0;  // J_c = |d|^2 / 2
  S j1;  // dJ_c/dtau
  S j2;  // d2J_c/dtau2
  S speed2;  // |dr/dtau|^2
};

// p_offset = (anchor - p) + start: the segment's first point relative to p.
template <typename S>
inline DistanceDerivatives<S> distance_derivatives(const HermiteSegment<S>& h, const Vec3<S>& p_offset, S tau) {
  const Vec3<S> d = p_offset + cubic_offset(h.a, h.b, h.c, tau);
  const Vec3<S> r1 = cubic_rate(h.a, h.b, h.c, tau);
  const Vec3<S> r2 = cubic_curvature(h.b, h.c, tau);
  DistanceDerivatives<S> out{};
  out.speed2 = r1.squaredNorm();
  out.j0 = S(0.5) * d.squaredNorm();
  out.j1 = d.dot(r1);
  out.j2 = d.dot(r2) + out.speed2;
  return out;
}

// J_c' alone (distance_derivatives' j1), for the sub-grid of a scanned segment.
template <typename S>
inline S distance_slope(const HermiteSegment<S>& h, const Vec3<S>& p_offset, S tau) {
  const Vec3<S> d = p_offset + cubic_offset(h.a, h.b, h.c, tau);
  return d.dot(cubic_rate(h.a, h.b, h.c, tau));
}

// J_c alone (distance_derivatives' j0).
template <typename S>
inline S half_distance2(const HermiteSegment<S>& h, const Vec3<S>& p_offset, S tau) {
  return S(0.5) * (p_offset + cubic_offset(h.a, h.b, h.c, tau)).squaredNorm();
}

// Newton steps on tau kept inside [lo, hi], where J_c' changes sign from - to +
// (Numerical Recipes' rtsafe: a Newton step leaving the bracket is replaced by bisection).
template <typename S>
inline S refine_in_bracket(const HermiteSegment<S>& h, const Vec3<S>& origin_minus_p, S lo, S hi, S tol) {
  S x = S(0.5) * (lo + hi);
  for (int it = 0; it < 60; ++it) {
    const DistanceDerivatives<S> f = distance_derivatives(h, origin_minus_p, x);
    if (f.j1 < S(0)) {
      lo = x;
    } else {
      hi = x;
    }
    S next = f.j2 > S(0) ? x - f.j1 / f.j2 : S(0.5) * (lo + hi);
    if (!(next > lo && next < hi)) next = S(0.5) * (lo + hi);
    const S step = std::abs(next - x);
    x = next;
    if (step <= tol || hi - lo <= tol) break;
  }
  return x;
}

}  // namespace detail

// What a pass estimated sample by sample carries from one sample's search to the next:
// a proof that the time window holds no point closer than the Newton point, so that
// step 2 (the safeguard's search of the window) can be skipped while the proof holds.
// It is built after a sample whose window search kept the Newton point, at that
// sample's position p_c, over the segments [first, last] (the window and the
// reference_super_block_size segments above it, the windows of the samples to come):
// - on the blocks [convex_first, convex_last] about the Newton point J_c'' > 0 for every
//   point within `slack` of p_c (BlockBound: speed_min^2 > (dmax + slack) accel_max), so
//   J_c has one minimum at most on them (J_c' increases through them);
// - every other block of [first, last] is at least `outside` from p_c (its sphere).
// A later sample at p, |p - p_c| = delta, whose window lies in [first, last] and whose
// Newton iteration converged in [convex_first, convex_last] at distance d, has that
// Newton point as the closest point of its window when delta < slack and
// d + delta < outside (less a roundoff margin): by the triangle inequality every point
// of the other blocks is more than outside - delta > d from p. The window's search is
// then skipped, unless the Newton point lies in the first or last segment of its block
// and J_c' is not negative at the block's first knot and positive at its last (a
// minimum on a knot, where the search may keep the copy of it found from across the
// knot). The arc extension beyond the window
// (step 3) runs as always, so the result is the search's own, bit for bit.
// A certificate names the reference it was built on, the view and its revision
// (ReferenceView::revision()); met on another reference, or on the same one finalized
// again (rebuilt in place), it is dropped and the search builds a new one. The pair is
// unique only while the view lives (a view constructed anew at the same address counts
// from 0 again), so a pass makes its own certificate or calls reset() first. A
// default-constructed one proves nothing.
template <typename S>
struct WindowCertificate {
  bool valid = false;
  const void* reference = nullptr;  // the ReferenceView it was built on
  std::uint32_t revision = 0;       // and that view's revision() then
  Vec3<S> p = Vec3<S>::Zero();      // p_c, relative to the reference's origin
  std::int32_t first = 0, last = -1;                // the segments it covers
  std::int32_t convex_first = 0, convex_last = -1;  // the segments of the convex blocks
  S slack = S(0);
  S outside = S(0);
  std::int32_t built_at = 0;     // the window's centre segment when it was built
  std::int32_t hold_until = -1;  // no rebuild before the window's centre reaches it
  // What it did, for benchmarks and tests: samples whose window search it replaced,
  // and the certificates built.
  std::int32_t used = 0;
  std::int32_t built = 0;

  void reset() { *this = WindowCertificate{}; }
};

// What closest_point found: where on the reference, the squared distance to it, the
// branch that found it, and the plain Newton iterations used.
template <typename S>
struct ClosestPoint {
  GridPoint<S> at{};
  S distance2 = S(0);
  CeeOutcome outcome = CeeOutcome::newton;
  std::uint8_t iterations = 0;
};

namespace detail {

// The search of closest_point (the top of the file) as its three steps: the plain
// Newton iteration of eq. (9), the safeguard over the time window, the arc-length
// extension beyond it. One object a search; it holds the best point so far and what
// the steps pass on to each other (the window, its ends, the Newton point).
template <typename S>
class ClosestPointSearch {
 public:
  ClosestPointSearch(const ReferenceView<S>& ref, const Vec3<S>& p, const GridPoint<S>& start,
                     const NewtonCeeOptions<S>& options, WindowCertificate<S>* certificate = nullptr)
      : ref_(ref), p_(p), start_(start), options_(options), certificate_(certificate),
        last_segment_(ref.segments() - 1),
        tol_(options.tolerance), dt_(ref.dt()), half_window_(half_window(ref, options.window)),
        k_lo_(std::max<std::int32_t>(0, start.segment - half_window_)),
        k_hi_(std::min<std::int32_t>(last_segment_, start.segment + half_window_)),
        closed_(ref.closed() && (k_lo_ > 0 || k_hi_ < last_segment_)), edge_lo_(k_lo_), edge_hi_(k_hi_),
        lo_end_(k_lo_), hi_end_(k_hi_) {}

  [[nodiscard]] ClosestPoint<S> run(const GridPoint<S>* guess) {
    newton(guess);
    if (certificate_ == nullptr) {
      search(k_lo_, k_hi_);
    } else if (certified(*certificate_)) {
      // The search's own decision where the proof holds, unless the minimum is within
      // roundoff of a knot of the Newton point's block: then the search runs (the
      // certificate stays for the samples after).
      if (newton_inside_block()) {
        ++certificate_->used;
      } else {
        search(k_lo_, k_hi_);
      }
    } else {
      search(k_lo_, k_hi_);
      certify(*certificate_);
    }
    const bool beyond_improved = search_beyond();
    // Every minimum of the window is bracketed by the steps (interior sign changes of
    // J_c', the knots between scanned segments, the window's ends), so this only guards
    // the contract: the result is never a point that was not examined.
    if (!(best_distance2_ < huge)) {
      const HermiteSegment<S> hs = ref_.segment(start_.segment);
      consider(start_,
               S(2) * distance_derivatives(hs, Vec3<S>((hs.anchor - p_) + hs.start), start_.tau).j0);
    }
    ClosestPoint<S> out;
    out.at = best_;
    out.distance2 = best_distance2_;
    out.iterations = iterations_;
    out.outcome = outcome(beyond_improved);
    return out;
  }

 private:
  static constexpr S huge = std::numeric_limits<S>::max();

  // The window's half-width in segments, at least 1 and at most the whole reference
  // (window / dt may overflow an int).
  [[nodiscard]] static std::int32_t half_window(const ReferenceView<S>& ref, S window) {
    const std::int32_t segments = ref.segments();
    const S window_segments = std::ceil(window / ref.dt());
    return window_segments < S(segments) ? std::max<std::int32_t>(1, static_cast<std::int32_t>(window_segments))
                                         : std::max<std::int32_t>(1, segments);
  }

  // 1. The plain Newton iteration of eq. (9), from `guess` where one lies in the window
  // (else from the sample's own time); a converged point is the first candidate.
  void newton(const GridPoint<S>* guess) {
    GridPoint<S> g = start_;
    if (guess != nullptr && guess->segment >= k_lo_ && guess->segment <= k_hi_) g = *guess;
    HermiteSegment<S> h = ref_.segment(g.segment);
    Vec3<S> o = (h.anchor - p_) + h.start;
    for (std::int32_t it = 0; it < options_.max_iterations; ++it) {
      const DistanceDerivatives<S> f = distance_derivatives(h, o, g.tau);
      iterations_ = static_cast<std::uint8_t>(it + 1);
      // Unsafe where the distance is not locally convex or the path speed vanishes.
      if (!(f.j2 > S(0)) || f.speed2 <= std::numeric_limits<S>::min()) break;
      const S step = -options_.step_size * f.j1 / f.j2;
      if (!std::isfinite(step) || std::abs(step) > S(half_window_)) break;
      S tau = g.tau + step;
      std::int32_t k = g.segment;
      while (tau > S(1) && k < k_hi_) {
        tau -= S(1);
        ++k;
      }
      while (tau < S(0) && k > k_lo_) {
        tau += S(1);
        --k;
      }
      if (tau < S(0) || tau > S(1)) break;  // left the window
      if (k != g.segment) {
        h = ref_.segment(k);
        o = (h.anchor - p_) + h.start;
      }
      g = GridPoint<S>{k, tau};
      if (std::abs(step) <= options_.tolerance) {
        newton_ok_ = true;
        break;
      }
    }
    if (newton_ok_) {
      best_ = g;
      best_distance2_ = S(2) * half_distance2(h, o, g.tau);
      best_distance_ = std::sqrt(best_distance2_);
    }
    newton_point_ = g;
  }

  void consider(const GridPoint<S>& at, S d2) {
    if (d2 < best_distance2_) {
      best_ = at;
      best_distance2_ = d2;
      best_distance_ = std::sqrt(d2);
      improved_ = true;
    }
  }

  // False for a bound that cannot hold a point closer than the best so far; else true,
  // and whether J_c'' > 0 on all of it is proven (see BlockBound).
  [[nodiscard]] bool examine(const BlockBound<S>& bound, bool& convex) const {
    const S centre_distance2 = (p_ - bound.centre).squaredNorm();
    if (best_distance_ < huge) {
      const S reach = bound.radius + best_distance_;
      if (centre_distance2 >= reach * reach) return false;
    }
    const S dmax = std::sqrt(centre_distance2) + bound.radius;
    convex = bound.speed_min * bound.speed_min > dmax * bound.accel_max;
    return true;
  }

  // J_c' at knot k in tau units, (r_k - p) . dt v_k: continuous across knots.
  [[nodiscard]] S knot_slope(std::int32_t k) const {
    return (ref_.relative_sample_position(k) - p_).dot(dt_ * ref_.sample_velocity(k));
  }

  // Segments [first, last] on which J_c' increases hold one minimum at most.
  void monotone_range(std::int32_t first, std::int32_t last) {
    // Where the Newton point lies in the range, it is that one minimum.
    if (newton_ok_ && newton_point_.segment >= first && newton_point_.segment <= last) return;
    const S s0 = knot_slope(first);
    const S s1 = knot_slope(last + 1);
    if (first == edge_lo_ && s0 >= S(0)) {
      consider(GridPoint<S>{first, S(0)}, (ref_.relative_sample_position(first) - p_).squaredNorm());
    }
    if (last == edge_hi_ && s1 <= S(0)) {
      consider(GridPoint<S>{last, S(1)}, (ref_.relative_sample_position(last + 1) - p_).squaredNorm());
    }
    if (!(s0 < S(0) && s1 > S(0))) return;
    std::int32_t lo_k = first, hi_k = last + 1;  // J_c'(lo_k) < 0 < J_c'(hi_k)
    while (hi_k - lo_k > 1) {
      const std::int32_t mid = lo_k + (hi_k - lo_k) / 2;
      if (knot_slope(mid) < S(0)) {
        lo_k = mid;
      } else {
        hi_k = mid;
      }
    }
    const HermiteSegment<S> hk = ref_.segment(lo_k);
    const Vec3<S> ok = (hk.anchor - p_) + hk.start;
    const S t_min = refine_in_bracket(hk, ok, S(0), S(1), tol_);
    consider(GridPoint<S>{lo_k, t_min}, (ok + cubic_offset(hk.a, hk.b, hk.c, t_min)).squaredNorm());
  }

  // Segment by segment, each pruned by the box of its Bezier hull, with sign
  // changes of J_c' on a sub-grid refined in their bracket. A minimum exactly on a knot
  // where r_p' = 0 (a cusp) has J_c' = 0 there, which roundoff in the two segments'
  // polynomials can make -0 at the end of one and +0 at the start of the next: the
  // sign change across the knot is checked too (end_slope_, the previous segment's J_c'
  // at tau = 1, when that segment was scanned just before).
  //   Before the box, a cheaper bound from the knots' distances D_0, D_1 to p and their
  // speeds M_0, M_1 (|dr/dtau|): with accel_max A of the block, |r'(tau)| <= M_0 + A tau
  // and <= M_1 + A (1 - tau), so the point at tau is at least D_0 - M_0 tau - A tau^2 / 2
  // and D_1 - M_1 (1 - tau) - A (1 - tau)^2 / 2 from p, and so at least their mean,
  //     (D_0 + D_1 - max(M_0, M_1) - A / 2) / 2.
  // Where that is beyond the best distance (less the box's roundoff margin) the segment
  // is skipped. D_i and M_i are formed once a knot.
  void scan_segments(std::int32_t first, std::int32_t last, S accel_max) {
    using Knot = typename ReferenceView<S>::Knot;
    Knot next = ref_.knot(first);
    S next_distance = (next.position - p_).norm();
    S next_speed = dt_ * next.velocity.norm();
    for (std::int32_t k = first; k <= last; ++k) {
      const Knot at = next;
      const S at_distance = next_distance, at_speed = next_speed;
      next = ref_.knot(k + 1);
      next_distance = (next.position - p_).norm();
      next_speed = dt_ * next.velocity.norm();
      if (best_distance_ < huge) {
        // |r_k|_inf <= |p|_inf + D_k: a margin at least the box's own, without the knots'
        // magnitudes.
        const S grow = ReferenceView<S>::box_margin(S(2) * p_magnitude_ + at_distance + next_distance);
        const S lower =
            S(0.5) * (at_distance + next_distance - std::max(at_speed, next_speed) - S(0.5) * accel_max) - grow;
        if (lower >= best_distance_) continue;
        if (ref_.knot_box_distance2(at, next, p_, grow, best_distance2_) >= best_distance2_) continue;
      }
      const HermiteSegment<S> hk = ref_.segment(k);
      const Vec3<S> ok = (hk.anchor - p_) + hk.start;
      constexpr int sub = 4;
      S tau_prev = S(0);
      S slope_prev = distance_slope(hk, ok, S(0));
      // A minimum at the searched range's first point, or on the knot between this
      // segment and the one before.
      const bool knot_minimum = end_segment_ == k - 1 && end_slope_ <= S(0);
      if ((k == edge_lo_ || knot_minimum) && slope_prev >= S(0)) {
        consider(GridPoint<S>{k, S(0)}, S(2) * half_distance2(hk, ok, S(0)));
      }
      for (int i = 1; i <= sub; ++i) {
        const S tau = S(i) / S(sub);
        const S slope = distance_slope(hk, ok, tau);
        // J_c' from <= 0 to >= 0 brackets a minimum; a zero exactly on a sub-grid point
        // (as at a cusp knot, where r_p' = 0) belongs to the interval on either side.
        if (slope_prev <= S(0) && slope >= S(0) && (slope_prev < S(0) || slope > S(0))) {
          const S t_min = refine_in_bracket(hk, ok, tau_prev, tau, tol_);
          consider(GridPoint<S>{k, t_min}, (ok + cubic_offset(hk.a, hk.b, hk.c, t_min)).squaredNorm());
        }
        tau_prev = tau;
        slope_prev = slope;
      }
      // A minimum at the searched range's last point.
      if (k == edge_hi_ && slope_prev <= S(0)) consider(GridPoint<S>{k, S(1)}, S(2) * half_distance2(hk, ok, S(1)));
      end_segment_ = k;
      end_slope_ = slope_prev;
    }
  }

  // 2. (and each part of 3.) Segments [r_lo, r_hi] in two levels: super-blocks of 256
  // segments, then blocks of 16, each clipped to the range.
  void search(std::int32_t r_lo, std::int32_t r_hi) {
    for (std::int32_t sb = r_lo / reference_super_block_size; sb <= r_hi / reference_super_block_size; ++sb) {
      bool convex = false;
      if (!examine(ref_.super_block_bound(sb), convex)) continue;
      const std::int32_t sb_first = std::max(r_lo, sb * reference_super_block_size);
      const std::int32_t sb_last = std::min(r_hi, sb * reference_super_block_size + reference_super_block_size - 1);
      if (convex) {
        monotone_range(sb_first, sb_last);
        continue;
      }
      for (std::int32_t b = sb_first / reference_block_size; b <= sb_last / reference_block_size; ++b) {
        if (!examine(ref_.block_bound(b), convex)) continue;
        const std::int32_t first = std::max(sb_first, b * reference_block_size);
        const std::int32_t last = std::min(sb_last, b * reference_block_size + reference_block_size - 1);
        if (convex) {
          monotone_range(first, last);
        } else {
          scan_segments(first, last, ref_.block_bound(b).accel_max);
        }
      }
    }
  }

  // The roundoff margin of the certificate's comparisons of distances up to `outside`
  // (the best distance when nothing lies outside the convex blocks).
  [[nodiscard]] S certificate_margin(S outside) const {
    return ReferenceView<S>::box_margin(S(2) * p_magnitude_ + (outside < huge ? outside : best_distance_));
  }

  // True when `c` proves the Newton point the closest point of the window
  // (WindowCertificate). A certificate that fails within four segments of being built
  // holds back the next build by a block.
  [[nodiscard]] bool certified(WindowCertificate<S>& c) const {
    if (!c.valid) return false;
    if (c.reference != static_cast<const void*>(&ref_) || c.revision != ref_.revision()) {
      // Another reference's, or this one's before it was rebuilt: build anew.
      c.valid = false;
      c.hold_until = -1;
      return false;
    }
    bool holds = newton_ok_ && k_lo_ >= c.first && k_hi_ <= c.last && newton_point_.segment >= c.convex_first &&
                 newton_point_.segment <= c.convex_last;
    if (holds) {
      const S delta = (p_ - c.p).norm();
      const S margin = certificate_margin(c.outside);
      holds = delta + margin < c.slack && best_distance_ + delta + margin < c.outside;
    }
    if (!holds) {
      c.valid = false;
      if (start_.segment - c.built_at < 4) c.hold_until = start_.segment + reference_block_size;
    }
    return holds;
  }

  // True when J_c' < 0 at the first knot of the Newton point's block and > 0 at its
  // last (the block clipped to the window). The search's ranges next to that block end
  // at these knots; where J_c' there is 0 to roundoff one of them brackets the same
  // minimum from across the knot and may keep that copy of it, a last bit closer. The
  // slopes are read only for a Newton point in the block's first or last segment: from
  // an interior one each knot is a whole segment away, over which J_c'' > 0 (proven)
  // sums to far more than the slope's roundoff.
  [[nodiscard]] bool newton_inside_block() const {
    const std::int32_t b = (newton_point_.segment / reference_block_size) * reference_block_size;
    const std::int32_t lo = std::max(k_lo_, b), hi = std::min(k_hi_, b + reference_block_size - 1);
    const std::int32_t k = newton_point_.segment;
    if (k > lo && k < hi) return true;
    return knot_slope(lo) < S(0) && knot_slope(hi + 1) > S(0);
  }

  // J_c'' > 0 on block bound `b` for every point within the returned slack of p_
  // (<= 0: not proven even at p_); its sphere's distance to p_ in `lower`.
  [[nodiscard]] S convexity_slack(const BlockBound<S>& b, S& lower) const {
    const S centre_distance = (p_ - b.centre).norm();
    lower = centre_distance - b.radius;
    if (!(b.speed_min > S(0))) return S(-1);
    if (!(b.accel_max > S(0))) return huge;
    return b.speed_min * (b.speed_min / b.accel_max) - (centre_distance + b.radius);
  }

  // The blocks [lo, hi] within [b_first, b_last] about block b0, grown from b0 by
  // blocks proven convex whose taking in keeps the proof's reach min(slack, outside - d)
  // at least what leaving them out would; returns their least slack (<= 0: b0 itself is
  // not proven convex).
  [[nodiscard]] S grow_convex(std::int32_t b0, std::int32_t b_first, std::int32_t b_last, std::int32_t& lo,
                              std::int32_t& hi) const {
    S lower = S(0);
    S slack = convexity_slack(ref_.block_bound(b0), lower);
    lo = hi = b0;
    if (!(slack > S(0))) return slack;
    const S d = best_distance_;
    const auto take = [&](std::int32_t b) {
      const S s = convexity_slack(ref_.block_bound(b), lower);
      if (!(s > S(0) && std::min(slack, s) >= lower - d)) return false;
      slack = std::min(slack, s);
      return true;
    };
    while (lo > b_first && take(lo - 1)) --lo;
    while (hi < b_last && take(hi + 1)) ++hi;
    return slack;
  }

  // After a window search that kept the Newton point: a certificate at p_ for the
  // windows of the samples to come (WindowCertificate).
  void certify(WindowCertificate<S>& c) const {
    if (start_.segment < c.hold_until) return;
    c.valid = false;
    if (!newton_ok_ || improved_) return;
    const std::int32_t first = k_lo_;
    const std::int32_t last = std::min(last_segment_, k_hi_ + reference_super_block_size);
    const std::int32_t b_first = first / reference_block_size, b_last = last / reference_block_size;
    std::int32_t lo = 0, hi = 0;
    const S slack = grow_convex(newton_point_.segment / reference_block_size, b_first, b_last, lo, hi);
    S outside = huge;
    if (slack > S(0)) {
      for (std::int32_t b = b_first; b <= b_last; ++b) {
        if (b >= lo && b <= hi) continue;
        const BlockBound<S>& bound = ref_.block_bound(b);
        outside = std::min(outside, (p_ - bound.centre).norm() - bound.radius);
      }
    }
    const S d = best_distance_;
    if (!(std::min(slack, outside - d) > certificate_margin(outside))) {
      c.hold_until = start_.segment + reference_block_size;
      return;
    }
    c.valid = true;
    c.reference = static_cast<const void*>(&ref_);
    c.revision = ref_.revision();
    c.p = p_;
    c.first = first;
    c.last = last;
    c.convex_first = lo * reference_block_size;
    c.convex_last = std::min(last_segment_, hi * reference_block_size + reference_block_size - 1);
    c.slack = slack;
    c.outside = outside;
    c.built_at = start_.segment;
    ++c.built;
  }

  // Knots in whole-super-block steps down from (up from) knot k until the chords
  // walked since `length` reach arc_ or the reference ends; adds the chords to length.
  // (Coarse steps: a slow stretch, as near a cusp, is a few steps, not hundreds; what
  // they cover beyond arc_ is searched too, pruned by the super-blocks' spheres.)
  [[nodiscard]] std::int32_t walk_down(std::int32_t k, S& length) const {
    Vec3<S> at = ref_.relative_sample_position(k);
    while (k > 0 && length < arc_) {
      const std::int32_t next = ((k - 1) / reference_super_block_size) * reference_super_block_size;
      const Vec3<S> r = ref_.relative_sample_position(next);
      length += (r - at).norm();
      at = r;
      k = next;
    }
    return k;
  }
  [[nodiscard]] std::int32_t walk_up(std::int32_t k, S& length) const {
    Vec3<S> at = ref_.relative_sample_position(k);
    while (k <= last_segment_ && length < arc_) {
      const std::int32_t next =
          std::min(last_segment_ + 1, (k / reference_super_block_size + 1) * reference_super_block_size);
      const Vec3<S> r = ref_.relative_sample_position(next);
      length += (r - at).norm();
      at = r;
      k = next;
    }
    return k;
  }

  // Segments [first, last] of the extension; an end flagged is the neighbourhood's
  // own end, whose end point is a candidate (the other continues a searched range).
  void search_part(std::int32_t first, std::int32_t last, bool first_is_end, bool last_is_end) {
    if (first > last) return;
    edge_lo_ = first_is_end ? first : -1;
    edge_hi_ = last_is_end ? last : -1;
    end_segment_ = -2;
    search(first, last);
  }

  // 3. Beyond the window, over at least arc_ = max(arc_min, arc_factor d_w) of arc each
  // side; true when it found a closer point than the window. Sets the neighbourhood's
  // ends lo_end_, hi_end_ (across the seam of a closed reference the first can be above
  // the last).
  [[nodiscard]] bool search_beyond() {
    const S window_distance = best_distance_;
    arc_ = std::max(options_.arc_min, options_.arc_factor * window_distance);
    if (!(window_distance < huge) || !(arc_ > S(0))) return false;
    const bool improved_in_window = improved_;
    improved_ = false;
    // A closed reference (its last sample is its first) continues across the seam: an
    // extension that reaches one end goes on from the other, short of what the window
    // and the other extension cover.
    std::int32_t below_lo = k_lo_;  // the lowest segment searched below the window (k_lo_: none)
    bool below_wrapped = false;
    if ((k_lo_ > 0 || closed_) && (ref_.relative_sample_position(k_lo_) - p_).norm() - arc_ < best_distance_) {
      S length = S(0);
      const std::int32_t k = walk_down(k_lo_, length);
      below_wrapped = closed_ && k == 0 && length < arc_;
      search_part(k, k_lo_ - 1, !below_wrapped, false);
      lo_end_ = below_lo = k;
      if (below_wrapped) {
        const std::int32_t k2 = std::max(k_hi_ + 1, walk_down(last_segment_ + 1, length));
        search_part(k2, last_segment_, true, false);
        lo_end_ = k2;
      }
    }
    if ((k_hi_ < last_segment_ || closed_) &&
        (ref_.relative_sample_position(k_hi_ + 1) - p_).norm() - arc_ < best_distance_) {
      S length = S(0);
      const std::int32_t knot = walk_up(k_hi_ + 1, length);
      const bool wraps = closed_ && knot == last_segment_ + 1 && length < arc_;
      // What the lower extension searched across the seam is not searched again.
      const std::int32_t top = below_wrapped ? std::min(knot - 1, lo_end_ - 1) : knot - 1;
      search_part(k_hi_ + 1, top, false, !wraps);
      hi_end_ = top;
      if (wraps && !below_wrapped) {
        const std::int32_t k2 = std::min(below_lo - 1, walk_up(0, length) - 1);
        search_part(0, k2, false, true);
        if (k2 >= 0) hi_end_ = k2;
      }
    }
    const bool found = improved_;
    improved_ = improved_ || improved_in_window;
    return found;
  }

  // Which branch found the closest point.
  [[nodiscard]] CeeOutcome outcome(bool beyond_improved) const {
    const bool at_lo = best_.segment == lo_end_ && best_.tau <= S(0);
    const bool at_hi = best_.segment == hi_end_ && best_.tau >= S(1);
    if (at_lo || at_hi) {
      const bool reference_edge = (at_lo && lo_end_ == 0) || (at_hi && hi_end_ == last_segment_);
      return reference_edge && !closed_ ? CeeOutcome::reference_end : CeeOutcome::window_edge;
    }
    if (beyond_improved) return CeeOutcome::beyond_window;
    if (newton_ok_ && improved_) {
      // The safeguard may only have found the Newton point again, to roundoff.
      const S dtau = std::abs(S(best_.segment - newton_point_.segment) + best_.tau - newton_point_.tau);
      if (dtau <= S(16) * tol_) return CeeOutcome::newton;
    }
    return newton_ok_ && !improved_ ? CeeOutcome::newton : CeeOutcome::safeguarded;
  }

  const ReferenceView<S>& ref_;
  const Vec3<S> p_;
  const S p_magnitude_ = p_.cwiseAbs().maxCoeff();
  const GridPoint<S> start_;
  const NewtonCeeOptions<S>& options_;
  WindowCertificate<S>* const certificate_;  // null: none
  const std::int32_t last_segment_;
  const S tol_;
  const S dt_;
  const std::int32_t half_window_;
  const std::int32_t k_lo_, k_hi_;  // the window's segments
  const bool closed_;               // the reference is closed and the window is not all of it
  // Step 1's result.
  bool newton_ok_ = false;
  GridPoint<S> newton_point_{};
  std::uint8_t iterations_ = 0;
  // The best point so far.
  GridPoint<S> best_{};
  S best_distance2_ = huge;
  S best_distance_ = huge;
  bool improved_ = false;  // a step after Newton's found a closer point
  // The ends of the range being searched whose end points are candidates (a range that
  // continues one already searched has no end point there: -1).
  std::int32_t edge_lo_, edge_hi_;
  // The segment scanned last and its J_c' at tau = 1 (scan_segments).
  std::int32_t end_segment_ = -2;
  S end_slope_ = S(0);
  // Step 3: the arc length of the extension, and the neighbourhood's first and last segments.
  S arc_ = S(0);
  std::int32_t lo_end_, hi_end_;
};

}  // namespace detail

// The closest point on the reference to p near `start`, searched within
// +-options.window seconds and the arc-length extension beyond (top of the file).
// p is relative to ref.origin(), as the stored samples are.
// The Newton iteration starts at `guess` where one is given inside the window (the
// recursion of Section III-B: the previous sample's t* one grid step on), else at
// `start`; the window is about `start` either way, so the result is the same to the
// Newton tolerance and only the number of iterations changes.
// `certificate`, if given, is the pass's WindowCertificate: the window's search is
// skipped where it proves the Newton point the window's closest point, and it is
// rebuilt after a search that could not use it. The result is the same either way.
template <typename S>
[[nodiscard]] inline ClosestPoint<S> closest_point(const ReferenceView<S>& ref, const Vec3<S>& p,
                                                   const GridPoint<S>& start, const NewtonCeeOptions<S>& options,
                                                   const GridPoint<S>* guess = nullptr,
                                                   WindowCertificate<S>* certificate = nullptr) {
  return detail::ClosestPointSearch<S>(ref, p, start, options, certificate).run(guess);
}

// Validation shared by the per-sample estimators.
template <typename S>
[[nodiscard]] inline Status check_cee_input(const ReferenceView<S>& ref, std::int32_t sample, const Vec3<S>& p,
                                            const Mat3<S>& actual_rotation) {
  if (!ref.finalized()) return Status(StatusCode::invalid_argument);
  if (sample < 0 || sample >= ref.size()) return Status(StatusCode::out_of_range, sample);
  // A point so far from the contour that its squared distance overflows (|p| ~ 1e154 m
  // in double, 1e19 m in float) has no meaningful contouring error. That distance is
  // finite only for a finite p, so one test passes the common case.
  const bool near = std::isfinite((p - ref.origin()).squaredNorm());
  const bool rotation_finite = all_finite(actual_rotation);
  if (near && rotation_finite) return Status::success();
  if (!rotation_finite || !all_finite(p)) return Status(StatusCode::non_finite_input, sample);
  return Status(StatusCode::out_of_range, sample);
}

// The last check of every estimator: a result that is not finite (an overflow the
// input checks could not foresee) is an error, and `out` is not written.
template <typename S>
[[nodiscard]] inline Status commit_result(const ContourError<S>& result, std::int32_t sample, ContourError<S>& out) {
  if (!all_finite(result.position) || !all_finite(result.rotation) || !all_finite(result.angles)) {
    return Status(StatusCode::out_of_range, sample);
  }
  out = result;
  return Status::success();
}

template <typename S>
inline void fill_orientation(const ReferenceView<S>& ref, const GridPoint<S>& at, const Mat3<S>& actual_rotation,
                             ContourError<S>& out) {
  const Mat3<S> reference = ref.orientation(at).toRotationMatrix();
  out.rotation.noalias() = reference * actual_rotation.transpose();
  out.angles = xyz_angles_from_rotation(out.rotation);
}

// The last steps of every estimator: the error's position part at `at`, the
// orientation error against the reference orientation there (eq. 11), and the check
// that nothing overflowed before `out` is written.
template <typename S>
[[nodiscard]] inline Status finish_estimate(const ReferenceView<S>& ref, std::int32_t sample, const GridPoint<S>& at,
                                            const Vec3<S>& position, CeeOutcome outcome, std::uint8_t iterations,
                                            const Mat3<S>& actual_rotation, ContourError<S>& out) {
  ContourError<S> result;
  result.position = position;
  result.t_star = at;
  result.outcome = outcome;
  result.iterations = iterations;
  fill_orientation(ref, at, actual_rotation, result);
  return commit_result(result, sample, out);
}

namespace detail {

// invalid_argument unless every option of `options` is usable.
template <typename S>
[[nodiscard]] inline Status check_cee_options(const NewtonCeeOptions<S>& options) {
  if (!(options.step_size > S(0)) || !(options.tolerance > S(0)) || options.max_iterations < 0 ||
      !(options.window > S(0)) || !std::isfinite(options.window) || !(options.arc_min >= S(0)) ||
      !std::isfinite(options.arc_min) || !(options.arc_factor >= S(0)) || !std::isfinite(options.arc_factor)) {
    return Status(StatusCode::invalid_argument);
  }
  return Status::success();
}

// newton_contour_error after its checks of the input, for a caller that made them: the
// options by check_cee_options, `guess` on the reference (or null), p and the rotation
// finite and p within the range check_cee_input allows (forward kinematics of finite
// joints gives that).
template <typename S>
[[nodiscard, gnu::flatten]] inline Status newton_estimate(const ReferenceView<S>& ref, std::int32_t sample, const Vec3<S>& p,
                                            const Mat3<S>& actual_rotation, const NewtonCeeOptions<S>& options,
                                            ContourError<S>& out, const GridPoint<S>* guess,
                                            WindowCertificate<S>* certificate = nullptr) {
  // Relative to the origin, where a float keeps the digits of the contour's extent;
  // p - origin itself is exact for p within a factor 2 of the origin (Sterbenz).
  const Vec3<S> p_relative = p - ref.origin();
  const ClosestPoint<S> closest = closest_point(ref, p_relative, ref.at_sample(sample), options, guess, certificate);
  const Vec3<S> position = ref.segment(closest.at.segment).offset_from(p_relative, closest.at.tau);
  return finish_estimate(ref, sample, closest.at, position, closest.outcome, closest.iterations, actual_rotation, out);
}

}  // namespace detail

// The 6-DOF synchronized contouring error of sample `sample` (eqs. 4-11): eps_p from
// the closest point r_p(t*), and the orientation error against the reference
// orientation at that same t* (eq. 11). On error `out` is not written.
// `guess`, if given, is where the Newton iteration starts (closest_point): a pass
// estimated sample by sample passes the previous sample's t* one grid step on
// (next_guess). invalid_argument for a guess off the reference (a segment outside
// [0, segments), tau outside [0, 1] or NaN). `certificate`, if given, is carried from
// sample to sample of the pass (WindowCertificate, closest_point): the same result,
// the window's search skipped where the certificate holds.
template <typename S>
[[nodiscard]] inline Status newton_contour_error(const ReferenceView<S>& ref, std::int32_t sample, const Vec3<S>& p,
                                                 const Mat3<S>& actual_rotation, const NewtonCeeOptions<S>& options,
                                                 ContourError<S>& out, const GridPoint<S>* guess = nullptr,
                                                 WindowCertificate<S>* certificate = nullptr) {
  CONTOUR_TRY(check_cee_input(ref, sample, p, actual_rotation));
  if (guess != nullptr &&
      (guess->segment < 0 || guess->segment >= ref.segments() || !(guess->tau >= S(0) && guess->tau <= S(1)))) {
    return Status(StatusCode::invalid_argument, sample);
  }
  CONTOUR_TRY(detail::check_cee_options(options));
  return detail::newton_estimate(ref, sample, p, actual_rotation, options, out, guess, certificate);
}

// The Newton start for the sample after one whose closest point is `t_star`: one grid
// step on (the arm moves one sample of its reference a sample), held at the end.
template <typename S>
[[nodiscard]] inline GridPoint<S> next_guess(const ReferenceView<S>& ref, const GridPoint<S>& t_star) {
  if (t_star.segment + 1 >= ref.segments()) return GridPoint<S>{ref.segments() - 1, S(1)};
  return GridPoint<S>{t_star.segment + 1, t_star.tau};
}

// The line-approximation contouring error of the paper's C3: the part of the tracking
// error normal to the reference tangent at the sample's own time, and the orientation
// tracking error at that time. At a cusp, where r_p' = 0, the tangent is the limit
// direction r_p''.
template <typename S>
[[nodiscard]] inline Status line_contour_error(const ReferenceView<S>& ref, std::int32_t sample, const Vec3<S>& p,
                                               const Mat3<S>& actual_rotation, ContourError<S>& out) {
  CONTOUR_TRY(check_cee_input(ref, sample, p, actual_rotation));
  const GridPoint<S> at = ref.at_sample(sample);
  const PathPoint<S> r = ref.evaluate(at);
  const Vec3<S> e = ref.segment(at.segment).offset_from(p - ref.origin(), at.tau);
  Vec3<S> tangent = r.velocity;
  const S tiny = std::sqrt(std::numeric_limits<S>::min());
  if (tangent.norm() <= tiny * ref.dt()) tangent = r.acceleration;
  const S n = tangent.norm();
  Vec3<S> position = e;
  if (n > tiny) {
    const Vec3<S> unit = tangent / n;  // normalized first: no 1/n^2 to overflow
    position = e - e.dot(unit) * unit;
  }
  return finish_estimate(ref, sample, at, position, CeeOutcome::line, std::uint8_t{0}, actual_rotation, out);
}

// The tracking error at the sample's own time: r_p(t) - p(t) and R_o(t) Theta(t)^T.
template <typename S>
[[nodiscard]] inline Status tracking_error(const ReferenceView<S>& ref, std::int32_t sample, const Vec3<S>& p,
                                           const Mat3<S>& actual_rotation, ContourError<S>& out) {
  CONTOUR_TRY(check_cee_input(ref, sample, p, actual_rotation));
  const GridPoint<S> at = ref.at_sample(sample);
  return finish_estimate(ref, sample, at, ref.segment(at.segment).offset_from(p - ref.origin(), at.tau),
                         CeeOutcome::tracking, std::uint8_t{0}, actual_rotation, out);
}

// The performance indexes of Section IV-A over a set of samples:
// ||eps_p||_rms, ||eps_p||_max, |dphi|_rms, |dtheta|_rms, |dpsi|_rms.
template <typename S>
struct PerformanceIndexes {
  S eps_p_rms = S(0);   // m
  S eps_p_max = S(0);   // m
  S dphi_rms = S(0);    // rad
  S dtheta_rms = S(0);  // rad
  S dpsi_rms = S(0);    // rad
  std::int32_t count = 0;
};

// Accumulates the indexes sample by sample, with compensated (Kahan) sums so that a
// float pass of 50,000 samples keeps its digits.
template <typename S>
class IndexAccumulator {
 public:
  void add(const ContourError<S>& e) {
    add_to(0, e.position.squaredNorm());
    add_to(1, e.angles.x() * e.angles.x());
    add_to(2, e.angles.y() * e.angles.y());
    add_to(3, e.angles.z() * e.angles.z());
    max_ = std::max(max_, e.position.norm());
    ++count_;
  }

  [[nodiscard]] PerformanceIndexes<S> result() const {
    PerformanceIndexes<S> out;
    out.count = count_;
    if (count_ == 0) return out;
    const S n = S(count_);
    out.eps_p_rms = std::sqrt(sum_[0] / n);
    out.eps_p_max = max_;
    out.dphi_rms = std::sqrt(sum_[1] / n);
    out.dtheta_rms = std::sqrt(sum_[2] / n);
    out.dpsi_rms = std::sqrt(sum_[3] / n);
    return out;
  }

 private:
  void add_to(int i, S value) {
    const S y = value - carry_[i];
    const S t = sum_[i] + y;
    carry_[i] = (t - sum_[i]) - y;
    sum_[i] = t;
  }

  S sum_[4] = {S(0), S(0), S(0), S(0)};
  S carry_[4] = {S(0), S(0), S(0), S(0)};
  S max_ = S(0);
  std::int32_t count_ = 0;
};

}  // namespace contour
