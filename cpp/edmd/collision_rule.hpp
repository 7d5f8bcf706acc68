// The collision rule of smooth inelastic hard spheres, Eq. (2.1) of the paper, as a pure
// function of the pair's velocities, contact normal, masses and restitution.
#pragma once

namespace edmd {

// Eq. (2.1) for a pair at contact. `unit` points from i to j and gn = unit . (v_j - v_i) < 0
// (that is sigma-hat . g_ij with sigma-hat from j to i and g_ij = v_i - v_j). Updates vi and
// vj in place and returns the momentum transfer J = (1 + alpha) mu gn (negative).
template <int D>
inline double apply_collision_rule(double* vi, double* vj, const double* unit, double gn,
                                   double mi, double mj, double alpha) {
  const double mu = mi * mj / (mi + mj);
  const double J = (1.0 + alpha) * mu * gn;
  const double fi = J / mi, fj = J / mj;
  for (int k = 0; k < D; ++k) {
    vi[k] += fi * unit[k];
    vj[k] -= fj * unit[k];
  }
  return J;
}

// Kinetic energy change of that collision (Sec. 2): -mu (1 - alpha^2) gn^2 / 2.
inline double collision_energy_change(double mi, double mj, double alpha, double gn) {
  const double mu = mi * mj / (mi + mj);
  return -0.5 * mu * (1.0 - alpha * alpha) * gn * gn;
}

}  // namespace edmd
