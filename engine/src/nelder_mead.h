// Internal to the engine: one Nelder-Mead run as a state machine (asks for
// points; the search evaluates every run's requests in one batch and hands
// the values back). docs/spec.md §6's coefficients 1, 2, 1/2, 1/2.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "vopt/engine/types.h"
#include "vopt/engine/view_sets.h"

namespace vopt::engine::internal {

inline constexpr double kDeg = std::numbers::pi / 180.0;

struct Vertex {
  Pose p;
  double f;  // minimised: -metric when maximising
};

inline Pose Add(Pose a, Pose b, double s) { return {a.theta + s * (b.theta - a.theta), a.phi + s * (b.phi - a.phi)}; }

// One Nelder-Mead run (Lagarias et al. coefficients 1, 2, 1/2, 1/2) as a
// state machine: it asks for points, the driver evaluates every run's
// requests in one batch and hands the values back.
class NelderMead {
 public:
  enum class Phase { kInit, kReflect, kExpand, kContractOut, kContractIn, kShrink, kDone };

  // evaluate_start: the start's value is not comparable (a lower-resolution
  // scan's) and is requested again with the simplex's two new vertices.
  NelderMead(Vertex start, double step, bool evaluate_start = false) {
    v_[0] = start;
    const double c = std::max(std::cos(start.p.phi), 0.2);  // keep theta steps sane near poles
    pending_ = {Pose{start.p.theta + step / c, start.p.phi}, Pose{start.p.theta, start.p.phi + step}};
    if (evaluate_start) pending_.insert(pending_.begin(), start.p);
    phase_ = Phase::kInit;
  }

  bool done() const { return phase_ == Phase::kDone; }
  // A reflection's possible follow-ups, computed exactly as Receive will
  // request them (the same expressions, so the same bits).
  std::vector<Pose> FollowUps() const {
    if (phase_ != Phase::kReflect) return {};
    return {Add(centroid_, v_[2].p, -2.0), Add(centroid_, pending_[0], 0.5), Add(centroid_, v_[2].p, 0.5)};
  }
  const std::vector<Pose>& requests() const { return pending_; }
  const Vertex& best() const { return v_[0]; }
  bool converged() const { return converged_; }

  void Stop() { phase_ = Phase::kDone; }

  void Receive(const std::vector<double>& f, double tol) {
    switch (phase_) {
      case Phase::kInit: {
        const size_t k = pending_.size() - 2;  // 1 when the start is evaluated here
        if (k == 1) v_[0] = {pending_[0], f[0]};
        v_[1] = {pending_[k], f[k]};
        v_[2] = {pending_[k + 1], f[k + 1]};
        NextIteration(tol);
        return;
      }
      case Phase::kReflect: {
        const double fr = f[0];
        xr_ = {pending_[0], fr};
        if (fr < v_[0].f) {
          Request(Phase::kExpand, {Add(centroid_, v_[2].p, -2.0)});
        } else if (fr < v_[1].f) {
          Accept(xr_, tol);
        } else if (fr < v_[2].f) {
          Request(Phase::kContractOut, {Add(centroid_, xr_.p, 0.5)});  // xr_.p is pending_[0]
        } else {
          Request(Phase::kContractIn, {Add(centroid_, v_[2].p, 0.5)});
        }
        return;
      }
      case Phase::kExpand:
        Accept(f[0] < xr_.f ? Vertex{pending_[0], f[0]} : xr_, tol);
        return;
      case Phase::kContractOut:
        if (f[0] <= xr_.f) {
          Accept({pending_[0], f[0]}, tol);
        } else {
          RequestShrink();
        }
        return;
      case Phase::kContractIn:
        if (f[0] < v_[2].f) {
          Accept({pending_[0], f[0]}, tol);
        } else {
          RequestShrink();
        }
        return;
      case Phase::kShrink:
        v_[1] = {pending_[0], f[0]};
        v_[2] = {pending_[1], f[1]};
        NextIteration(tol);
        return;
      case Phase::kDone:
        return;
    }
  }

 private:
  void Request(Phase phase, std::vector<Pose> poses) {
    phase_ = phase;
    pending_ = std::move(poses);
  }
  void RequestShrink() { Request(Phase::kShrink, {Add(v_[0].p, v_[1].p, 0.5), Add(v_[0].p, v_[2].p, 0.5)}); }
  void Accept(Vertex x, double tol) {
    v_[2] = x;
    NextIteration(tol);
  }
  void NextIteration(double tol) {
    std::sort(v_.begin(), v_.end(), [](const Vertex& a, const Vertex& b) { return a.f < b.f; });
    double span = 0.0;
    for (int a = 0; a < 3; ++a) {
      for (int b = a + 1; b < 3; ++b) span = std::max(span, GreatCircleAngle(v_[a].p, v_[b].p));
    }
    if (span < tol) {
      converged_ = true;
      phase_ = Phase::kDone;
      pending_.clear();
      return;
    }
    centroid_ = Add(v_[0].p, v_[1].p, 0.5);
    Request(Phase::kReflect, {Add(centroid_, v_[2].p, -1.0)});
  }

  std::array<Vertex, 3> v_{};
  Vertex xr_{};
  Pose centroid_{};
  std::vector<Pose> pending_;
  Phase phase_ = Phase::kDone;
  bool converged_ = false;
};

}  // namespace vopt::engine::internal
