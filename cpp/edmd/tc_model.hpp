// The TC model (Luding & McNamara 1998) as a restitution policy: a collision is elastic when
// either partner collided less than t_c (physical time) ago, which stops inelastic collapse.
#pragma once

#include <cmath>
#include <stdexcept>

namespace edmd {

class TcModel {
 public:
  explicit TcModel(double tc = 0) { set_time(tc); }

  void set_time(double tc) {
    if (!(tc >= 0) || !std::isfinite(tc)) throw std::invalid_argument("tc must be >= 0");
    tc_ = tc;
  }
  double time() const { return tc_; }

  // Restitution of a collision at internal time tau whose partners last collided at
  // last_i, last_j; lambda converts physical to internal time spans (dtau = lambda dt).
  // Branch-free: it fires rarely, but the partner test is unpredictable.
  double restitution(double alpha, double tau, double last_i, double last_j, double lambda,
                     bool& made_elastic) const {
    const double tc_tau = tc_ * lambda;
    made_elastic = (alpha < 1.0) & (tc_ > 0) & ((tau - last_i < tc_tau) | (tau - last_j < tc_tau));
    return made_elastic ? 1.0 : alpha;
  }

 private:
  double tc_ = 0;
};

}  // namespace edmd
