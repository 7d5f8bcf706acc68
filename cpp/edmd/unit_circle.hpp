// sin and cos of 2 pi u for any real u (in turns), from a table of 1024 points on the unit
// circle and a Taylor step of at most 2 pi/1024: about 2 ulp, several times cheaper than
// the libm pair. The homogeneity monitors take 3 N of them per sample (docs/performance.md).
#pragma once

#include <cmath>

namespace edmd {

class UnitCircle {
 public:
  static constexpr int kPoints = 1024;

  static const UnitCircle& get() {
    static const UnitCircle table;
    return table;
  }

  // s = sin(2 pi u), c = cos(2 pi u).
  inline void sincos_turns(double u, double& s, double& c) const {
    const double scaled = u * kPoints;
    const double j = std::floor(scaled);
    // phi in [0, 2 pi/1024): the sine series to phi^5, the cosine's to phi^6, leave
    // terms below 1e-19
    const double phi = (scaled - j) * (2.0 * M_PI / kPoints);
    const double p2 = phi * phi;
    const double sp = phi * (1.0 - p2 * (1.0 / 6.0) * (1.0 - p2 * (1.0 / 20.0)));
    const double cp = 1.0 - p2 * 0.5 * (1.0 - p2 * (1.0 / 12.0) * (1.0 - p2 * (1.0 / 30.0)));
    const int k = static_cast<int>(static_cast<long long>(j) & (kPoints - 1));
    s = sin_[k] * cp + cos_[k] * sp;
    c = cos_[k] * cp - sin_[k] * sp;
  }

 private:
  UnitCircle() {
    for (int k = 0; k < kPoints; ++k) {
      sin_[k] = std::sin(2.0 * M_PI * k / kPoints);
      cos_[k] = std::cos(2.0 * M_PI * k / kPoints);
    }
  }
  double sin_[kPoints];
  double cos_[kPoints];
};

}  // namespace edmd
