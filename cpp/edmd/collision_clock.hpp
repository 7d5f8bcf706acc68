// The collision-number clock s (Eq. 2.22, ds = n sqrt(2 T) dt) and the map from the
// engine's internal time tau to physical time.
//
// Rescaled mode: physical velocities are lambda times the stored ones and the stored
// dynamics runs in tau with dt = dtau / lambda, so a global velocity scale is lambda *= f
// (O(1), event order unchanged) and moves the physical-time anchor. s is piecewise linear
// in tau: its rate changes only when the fluid kinetic energy does (at a collision).
#pragma once

#include <cmath>

namespace edmd {

template <int D>
class CollisionClock {
 public:
  CollisionClock() = default;
  CollisionClock(double number_density, int n_fluid)
      : number_density_(number_density), n_fluid_(n_fluid) {}

  double s_at(double tau) const { return s_anchor_ + rate_ * (tau - tau_s_anchor_); }
  // ds / dtau; zero when the fluid is at rest.
  double rate() const { return rate_; }
  // The internal time at which s reaches s_target (rate > 0).
  double tau_at_s(double s_target) const { return tau_s_anchor_ + (s_target - s_anchor_) / rate_; }
  double phys_time(double tau) const { return phys_anchor_ + (tau - tau_anchor_) / lambda_; }
  // Physical velocity per stored velocity.
  double lambda() const { return lambda_; }

  // The fluid kinetic energy (stored velocities) is now `energy`.
  void set_energy(double energy) {
    const double T = 2.0 * energy / (D * (double)n_fluid_);
    rate_ = T > 0 ? number_density_ * std::sqrt(2.0 * T) : 0.0;
  }
  // The fluid kinetic energy changed to `energy` at tau: s keeps its value there.
  void energy_changed(double tau, double energy) {
    s_anchor_ += rate_ * (tau - tau_s_anchor_);
    tau_s_anchor_ = tau;
    set_energy(energy);
  }
  // All velocities scaled by f at tau: physical time keeps its value there.
  void scale_velocities(double tau, double f) {
    phys_anchor_ = phys_time(tau);
    tau_anchor_ = tau;
    lambda_ *= f;
  }
  // lambda folded into the velocities and tau's origin moved to `tau`
  // (tau' = (tau'' - tau) / lambda); set_energy must follow.
  void renormalise(double tau) {
    const double tp = phys_time(tau);
    s_anchor_ = s_at(tau);
    tau_s_anchor_ = 0;
    phys_anchor_ = tp;
    tau_anchor_ = 0;
    lambda_ = 1.0;
  }

  // Checkpoint: lambda, physical and tau anchors, s anchor, its tau, rate (this order).
  void save(double* out) const {
    out[0] = lambda_;
    out[1] = phys_anchor_;
    out[2] = tau_anchor_;
    out[3] = s_anchor_;
    out[4] = tau_s_anchor_;
    out[5] = rate_;
  }
  void load(const double* in) {
    lambda_ = in[0];
    phys_anchor_ = in[1];
    tau_anchor_ = in[2];
    s_anchor_ = in[3];
    tau_s_anchor_ = in[4];
    rate_ = in[5];
  }

 private:
  double number_density_ = 0;  // fluid n (the mean free path is 1 / n in units of sigma)
  int n_fluid_ = 1;
  double lambda_ = 1.0;
  double phys_anchor_ = 0, tau_anchor_ = 0;  // t(tau) = phys_anchor + (tau - tau_anchor) / lambda
  double s_anchor_ = 0, tau_s_anchor_ = 0;   // s(tau) = s_anchor + rate (tau - tau_s_anchor)
  double rate_ = 0;
};

}  // namespace edmd
