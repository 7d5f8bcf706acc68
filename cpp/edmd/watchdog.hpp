// The collapse watchdog: throws CollapseError when collisions per particle per unit s
// explode (inelastic collapse), when nothing advances, or when the clocks stop being finite.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace edmd {

class CollapseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CollapseWatchdog {
 public:
  explicit CollapseWatchdog(double collapse_ratio = 1000.0) : collapse_ratio_(collapse_ratio) {}

  // A check is worth its O(1) cost once every particle had a few events.
  bool due(uint64_t events, int n) const {
    return events - events_at_check_ >= (uint64_t)(16 * (uint64_t)n);
  }
  void check(uint64_t events, uint64_t collisions, double s, double tau, int n) {
    const double per_particle = 2.0 * (double)(collisions - collisions_at_check_) / n;
    const double ds = s - s_at_check_;
    if (!std::isfinite(s) || !std::isfinite(tau))
      throw CollapseError("time or s clock is no longer finite");
    if (per_particle > 1.0 && per_particle > collapse_ratio_ * ds)
      throw CollapseError("inelastic collapse: " + std::to_string(per_particle) +
                          " collisions per particle while s advanced by " + std::to_string(ds) +
                          "; use a larger tc_model or alpha closer to 1");
    if (per_particle == 0.0 && ds == 0.0)
      throw CollapseError("no progress: neither collisions nor time advance");
    events_at_check_ = events;
    collisions_at_check_ = collisions;
    s_at_check_ = s;
  }

  // Checkpoint.
  uint64_t events_at_check() const { return events_at_check_; }
  uint64_t collisions_at_check() const { return collisions_at_check_; }
  double s_at_check() const { return s_at_check_; }
  void restore(uint64_t events, uint64_t collisions, double s) {
    events_at_check_ = events;
    collisions_at_check_ = collisions;
    s_at_check_ = s;
  }

 private:
  double collapse_ratio_;
  uint64_t events_at_check_ = 0, collisions_at_check_ = 0;
  double s_at_check_ = 0;
};

}  // namespace edmd
