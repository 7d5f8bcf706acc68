// Event-driven MD of smooth inelastic hard spheres (D = 3) / disks (D = 2).
//
// Algorithm (see shared/notes/edmd-algorithms.md):
//  * one scheduled event per particle (its best collision or its next cell crossing),
//    validated lazily by the partner's collision counter;
//  * O(1) Paul calendar queue (calendar.hpp), pop order a total order on (time, slot);
//  * cell list (width >= largest contact distance) with cell-crossing events; on a crossing
//    only the newly exposed slab of cells is scanned while the stored best collision is
//    still valid; cells in a blocked (4^3 / 8^2) layout, particle storage re-sorted by cell
//    at every renormalisation for cache locality (ident/where map slots to particle ids);
//  * lazy per-particle clocks: (x, v, t) per particle, free-streamed only when it takes
//    part in an event; the hot record (x, v, t, counter, cell link) is one 64-byte line in
//    3D, everything else touched per event is a second line (Event);
//  * scans gather the non-empty neighbour cells first and prefetch, then test all pairs
//    branch-free (approaching, hitting, cheap reject t >= c / (-2b) against the best time on
//    entry) into a short kept list, then the cancellation-free root t = c/(-b + sqrt(b^2 - ac))
//    of the kept pairs only;
//  * the collision rule is Eq. (2.1) of the paper with a restitution per species pair;
//  * rescaled HCS mode: physical velocities are lambda * stored ones and the stored dynamics
//    runs in tau with dt = dtau / lambda; a global velocity rescale is lambda *= f, O(1),
//    event queue untouched (hard-sphere event order is invariant under a velocity scale);
//    lambda is folded into the particles at each O(N) renormalisation (which also moves
//    the time origin, removes round-off momentum and re-sums the energy);
//  * TC model (Luding & McNamara 1998): a collision is elastic when either partner
//    collided less than t_c ago; a watchdog throws CollapseError when collisions per
//    particle per unit s explode or nothing advances.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "calendar.hpp"
#include "hugealloc.hpp"

namespace edmd {

class CollapseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Counters {
  uint64_t events = 0;
  uint64_t collisions = 0;
  uint64_t cell_crossings = 0;
  uint64_t invalid_events = 0;
  uint64_t tc_elastic = 0;
  uint64_t overlap_now = 0;     // overlapping and approaching: collided at once
  uint64_t receding_skip = 0;   // popped collision no longer approaching (round-off)
  uint64_t rescales = 0;
  uint64_t renormalisations = 0;
  uint64_t full_scans = 0;
  uint64_t sorts = 0;
  uint64_t slab_scans = 0;
};

struct Params {
  double L = 0;
  int n_fluid = 0;            // particles [0, n_fluid) are fluid, the rest impurities
  double mass[2] = {1, 1};
  double diam[2] = {1, 1};
  double alpha[2][2] = {{1, 1}, {1, 1}};
  double tc = 0;              // TC-model time
  double number_density = 0;  // fluid n, for the s clock (l = 1/n)
  double cell_factor = 1.0;   // cell width >= cell_factor * largest contact distance
  double collapse_ratio = 1000.0;  // collisions per particle per unit s that means collapse
};

template <int D>
class System {
 public:
  struct alignas(D == 3 ? 64 : 16) Hot {  // 3D: exactly one cache line; 2D: 48 bytes
    double x[D];
    double v[D];
    double t;        // time of x
    uint32_t coll;   // 2 * collision count + species (lowest bit)
    int32_t next;    // next particle in the same cell
  };
  // Everything else touched per event, in one cache line.
  struct alignas(64) Event {
    double tcol;      // best predicted collision (absolute time) or +inf
    double tcross;    // next cell crossing
    double tlc;       // time of the last collision (TC model)
    int32_t partner;  // -1: none
    uint32_t pcoll;   // partner's counter when predicted
    int32_t cdir;     // crossing: 2 * axis + (1 if upward)
    int32_t cprev;    // previous particle in the same cell
    int32_t cc[D];    // cell coordinates
    int32_t img[D];   // periodic images crossed (unwrapped = x + img L)
  };

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  System(const Params& p, const double* pos, const double* vel, const int* species, int n)
      : P(p), N(n) {
    if (n < 2) throw std::invalid_argument("need at least 2 particles");
    if (!(p.L > 0) || !std::isfinite(p.L)) throw std::invalid_argument("box length must be > 0");
    if (p.n_fluid < 1 || p.n_fluid > n) throw std::invalid_argument("n_fluid must be in [1, n]");
    for (int a = 0; a < 2; ++a) {
      if (!(p.mass[a] > 0) || !std::isfinite(p.mass[a]))
        throw std::invalid_argument("masses must be positive and finite");
      if (!(p.diam[a] > 0) || !std::isfinite(p.diam[a]))
        throw std::invalid_argument("diameters must be positive and finite");
      for (int b = 0; b < 2; ++b)
        if (!(p.alpha[a][b] > 0 && p.alpha[a][b] <= 1))
          throw std::invalid_argument("restitution coefficients must be in (0, 1]");
    }
    if (!(p.tc >= 0) || !std::isfinite(p.tc)) throw std::invalid_argument("tc must be >= 0");
    if (!(p.number_density > 0)) throw std::invalid_argument("number density must be > 0");
    if (!(p.cell_factor >= 1.0)) throw std::invalid_argument("cell_factor must be >= 1");
    L = p.L;
    multi = false;
    for (int i = 0; i < n; ++i) {
      if (species[i] != 0 && species[i] != 1)
        throw std::invalid_argument("species must be 0 (fluid) or 1 (impurity)");
      if (species[i] != (i >= p.n_fluid ? 1 : 0))
        throw std::invalid_argument("species must be 0 for the first n_fluid particles, 1 after");
      if (species[i]) multi = true;
    }
    for (int a = 0; a < 2; ++a) {
      mass[a] = p.mass[a];
      for (int b = 0; b < 2; ++b) {
        sig[a][b] = 0.5 * (p.diam[a] + p.diam[b]);
        sig2[a][b] = sig[a][b] * sig[a][b];
      }
    }
    const double dmax = multi ? std::max({sig[0][0], sig[0][1], sig[1][1]}) : sig[0][0];
    nc = (int)std::floor(L / (dmax * p.cell_factor));
    if (nc < 3)
      throw std::invalid_argument("box too small: need at least 3 cells of the largest contact "
                                  "distance per side");
    w = L / nc;
    // Cell walls: bnd[c] = c * w, bnd[nc] = L exactly (the values crossing_time snaps to).
    bnd.resize(nc + 1);
    for (int c = 0; c < nc; ++c) bnd[c] = c * w;
    bnd[nc] = L;
    // Blocked cell layout (4x4x4 in 3D, 8x8 in 2D): a 3^D neighbourhood touches few cache
    // lines of head[], and the cell-sorted particle order is local in all directions.
    // Cell index = sum over axes of cpart[k][coordinate].
    {
      const int B = D == 3 ? 4 : 8;
      const int nb = (nc + B - 1) / B;
      int bd = 1;
      for (int k = 0; k < D; ++k) bd *= B;
      ncell = bd;
      for (int k = 0; k < D; ++k) ncell *= nb;
      long long bstride = bd, lstride = 1;
      for (int k = 0; k < D; ++k) {
        cpart[k].resize(nc);
        for (int x = 0; x < nc; ++x) cpart[k][x] = (int32_t)((x / B) * bstride + (x % B) * lstride);
        bstride *= nb;
        lstride *= B;
      }
      // Per axis and cell coordinate c: the cell index parts of c - 1, c, c + 1 (wrapped)
      // and, shared by all axes, their periodic shifts. A table lookup instead of branches.
      nbr_sh.resize(3 * (size_t)nc);
      for (int k = 0; k < D; ++k) {
        nbr_idx[k].resize(3 * (size_t)nc);
        for (int c = 0; c < nc; ++c)
          for (int o = 0; o < 3; ++o) {
            int n = c + o - 1;
            double sh = 0;
            if (n < 0) {
              n += nc;
              sh = -L;
            } else if (n >= nc) {
              n -= nc;
              sh = L;
            }
            nbr_idx[k][3 * c + o] = cpart[k][n];
            nbr_sh[3 * c + o] = sh;
          }
      }
    }
    large = (size_t)n * (sizeof(Hot) + sizeof(Event)) > kLargeBytes;
    hot.resize(n);
    ident.resize(n);
    where.resize(n);
    for (int i = 0; i < n; ++i) ident[i] = where[i] = i;
    ev.resize(n);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < D; ++k) ev[i].img[k] = 0;
    for (int i = 0; i < n; ++i) ev[i].tlc = -kInf;
    head.assign(ncell, -1);
    for (int i = 0; i < n; ++i) {
      Hot& h = hot[i];
      for (int k = 0; k < D; ++k) {
        double x = pos[(size_t)i * D + k], v = vel[(size_t)i * D + k];
        if (!std::isfinite(x) || !std::isfinite(v))
          throw std::invalid_argument("positions and velocities must be finite");
        x -= L * std::floor(x / L);
        if (x >= L) x -= L;
        if (x < 0) x = 0;
        h.x[k] = x;
        h.v[k] = v;
      }
      h.t = 0;
      h.coll = (uint32_t)species[i];
      h.next = -1;
      for (int k = 0; k < D; ++k) {
        int ck = (int)std::floor(h.x[k] / w);
        if (ck >= nc) ck = nc - 1;
        if (ck < 0) ck = 0;
        ev[i].cc[k] = ck;
      }
      cell_insert(i, cell_of(i));
    }
    double mg = min_gap_ratio();
    if (mg < 1.0 - 1e-12)
      throw std::invalid_argument("initial configuration has overlapping particles (min r/sigma = " +
                                  std::to_string(mg) + ")");
    t_now = 0;
    recompute_energy();
    s_acc = 0;
    t_rate = 0;
    sort_by_cell();  // cache locality from the start
    cnt.sorts = 0;
    build_queue(true);
  }

  // ------------------------------------------------------------------ settings
  void set_elastic(bool e) { force_elastic = e; }
  void set_rescale(long long every_collisions, double T_target) {
    if (every_collisions < 0) throw std::invalid_argument("rescale interval must be >= 0");
    if (every_collisions > 0 && !(T_target > 0))
      throw std::invalid_argument("rescale target temperature must be > 0");
    rescale_every = every_collisions;
    rescale_T = T_target;
    last_rescale_coll = cnt.collisions;
  }
  void set_tc(double tc) {
    if (!(tc >= 0) || !std::isfinite(tc)) throw std::invalid_argument("tc must be >= 0");
    P.tc = tc;
  }

  // ------------------------------------------------------------------ queries
  double temperature() const {
    double e = 0;
    for (int i = 0; i < P.n_fluid; ++i) {
      double v2 = 0;
      for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
      e += v2;
    }
    return lambda * lambda * mass[0] * e / (D * (double)P.n_fluid);
  }
  double species_temperature(int s) const {
    double e = 0;
    int cnt_s = 0;
    for (int i = 0; i < N; ++i) {
      if ((int)(hot[i].coll & 1u) != s) continue;
      double v2 = 0;
      for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
      e += v2;
      ++cnt_s;
    }
    if (cnt_s == 0) return std::nan("");
    return lambda * lambda * mass[s] * e / (D * (double)cnt_s);
  }
  double s_now() const { return s_acc + rate * (t_now - t_rate); }

  // Minimum of r_ij / sigma_ij over all pairs in neighbouring cells (at t_now).
  double min_gap_ratio() const {
    double best = kInf;
    for (int i = 0; i < N; ++i) {
      double xi[D];
      pos_at(i, t_now, xi);
      int idx[D][3];
      double sh[D][3];
      neighbour_tables(i, idx, sh);
      for_each_neighbour_cell(idx, sh, [&](int c, const double* s) {
        for (int j = head[c]; j >= 0; j = hot[j].next) {
          if (j <= i) continue;
          double xj[D], r2 = 0;
          pos_at(j, t_now, xj);
          for (int k = 0; k < D; ++k) {
            double d = xj[k] + s[k] - xi[k];
            r2 += d * d;
          }
          double q = std::sqrt(r2) / sigma(i, j);
          if (q < best) best = q;
        }
      });
    }
    return best;
  }

  // ------------------------------------------------------------------ advancing
  // Run until n more collisions happened (or max_events events). Returns collisions done.
  long long advance_collisions(long long ncoll, long long max_events) {
    return large ? advance_collisions_t<true>(ncoll, max_events)
                 : advance_collisions_t<false>(ncoll, max_events);
  }
  // Run until the s clock reaches s_target (stopping before the event that would pass it)
  // or max_events events were processed. Returns true when s_target was reached; then
  // sample_time() is the time at which s == s_target.
  bool advance_to_s(double s_target, long long max_events) {
    return large ? advance_to_s_t<true>(s_target, max_events)
                 : advance_to_s_t<false>(s_target, max_events);
  }

  // Each loop is compiled once per pipeline depth (see step), so the small-system loop is
  // exactly as tight as without the large-system path.
  template <bool Large>
  long long advance_collisions_t(long long ncoll, long long max_events) {
    uint64_t target = cnt.collisions + (uint64_t)std::max(0LL, ncoll);
    uint64_t ev0 = cnt.events;
    while (cnt.collisions < target && (long long)(cnt.events - ev0) < max_events) {
      int i = queue.top();
      if (i < 0) throw CollapseError("no events left: all particles are at rest");
      step<Large>(i);
    }
    return (long long)(cnt.collisions - (target - (uint64_t)std::max(0LL, ncoll)));
  }

  template <bool Large>
  bool advance_to_s_t(double s_target, long long max_events) {
    uint64_t ev0 = cnt.events;
    for (;;) {
      int i = queue.top();
      double tn = i >= 0 ? queue.key(i) : kInf;
      double s_next = s_acc + rate * (tn - t_rate);
      if (s_next >= s_target) {
        if (!(rate > 0)) throw CollapseError("the s clock does not advance (T = 0)");
        double ts = t_rate + (s_target - s_acc) / rate;
        if (ts > tn) ts = tn;
        if (ts < t_now) ts = t_now;
        t_sample = ts;
        return true;
      }
      if ((long long)(cnt.events - ev0) >= max_events) return false;
      step<Large>(i);
    }
  }

  // ------------------------------------------------------------------ sampling
  double sample_time() const { return t_sample; }
  void unwrapped_positions_at(double t, const int* idx, int m, double* out) const {
    for (int a = 0; a < m; ++a) {
      int i = where[idx[a]];
      double x[D];
      pos_at(i, t, x);
      for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = x[k] + L * (double)ev[i].img[k];
    }
  }
  void velocities_of(const int* idx, int m, double* out) const {
    for (int a = 0; a < m; ++a)
      for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = lambda * hot[where[idx[a]]].v[k];
  }
  // Wrapped positions of all particles at time t (into [0, L)).
  void positions_at(double t, double* out) const {
    for (int i = 0; i < N; ++i) {
      double x[D];
      pos_at(i, t, x);
      for (int k = 0; k < D; ++k) {
        double y = x[k];
        if (y >= L) y -= L;
        if (y < 0) y += L;
        out[(size_t)ident[i] * D + k] = y;
      }
    }
  }
  void all_velocities(double* out) const {
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < D; ++k) out[(size_t)ident[i] * D + k] = lambda * hot[i].v[k];
  }
  // Homogeneity monitors at time t: transverse-velocity ratio and S(k_min).
  void monitors_at(double t, double& transverse, double& sk) const {
    const double kk = 2.0 * M_PI / L;
    // For each axis a: J_b = sum m v_b e^{i k x_a}, rho = sum e^{i k x_a}.
    double jr[D][D] = {}, ji[D][D] = {}, rr[D] = {}, ri[D] = {};
    double norm = 0;
    for (int i = 0; i < N; ++i) {
      double x[D];
      pos_at(i, t, x);
      double m = mass[hot[i].coll & 1u];
      double v2 = 0;
      for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
      norm += m * m * v2;
      for (int a = 0; a < D; ++a) {
        double sn = std::sin(kk * x[a]), cs = std::cos(kk * x[a]);
        rr[a] += cs;
        ri[a] += sn;
        for (int b = 0; b < D; ++b) {
          if (b == a) continue;
          jr[a][b] += m * hot[i].v[b] * cs;
          ji[a][b] += m * hot[i].v[b] * sn;
        }
      }
    }
    double num = 0, s = 0;
    for (int a = 0; a < D; ++a) {
      s += rr[a] * rr[a] + ri[a] * ri[a];
      for (int b = 0; b < D; ++b)
        if (b != a) num += jr[a][b] * jr[a][b] + ji[a][b] * ji[a][b];
    }
    transverse = norm > 0 ? num / ((D - 1) * norm) : std::nan("");
    sk = s / (D * (double)N);
  }

  // ------------------------------------------------------------------ rescaling
  // Physical velocities are v = lambda * u with u the stored ones; the stored dynamics runs
  // in an internal time tau with dt = dtau / lambda. Hard-sphere event order is invariant
  // under a velocity scale, so multiplying all velocities by f is lambda *= f: O(1), the
  // event queue is untouched. lambda is folded into u at each renormalisation (O(N)).
  void scale_velocities(double f) {
    if (!(f > 0) || !std::isfinite(f)) throw std::invalid_argument("scale factor must be > 0");
    tphys_anchor = phys_time(t_now);
    tau_anchor = t_now;
    lambda *= f;
    ++cnt.rescales;
  }
  // Rescale so the fluid temperature becomes T (exact O(N) sum); returns ln(T_before / T).
  double rescale_temperature(double T) {
    if (!(T > 0) || !std::isfinite(T)) throw std::invalid_argument("temperature must be > 0");
    double T0 = temperature();
    if (!(T0 > 0)) throw CollapseError("fluid temperature is zero");
    double lr = std::log(T0 / T);
    scale_velocities(std::sqrt(T / T0));
    return lr;
  }
  double phys_time(double tau) const { return tphys_anchor + (tau - tau_anchor) / lambda; }

  // Fold lambda into the velocities and move the time origin to now:
  // u' = lambda u, tau' = (tau - tau_now) / lambda. O(N), then the queue is re-bucketed.
  void renormalise() {
    const double t0 = t_now;
    const double inv = 1.0 / lambda;
    const double tp = phys_time(t0);
    for (int i = 0; i < N; ++i) {
      sync(i, t0);
      Hot& h = hot[i];
      h.t = 0;
      for (int k = 0; k < D; ++k) h.v[k] *= lambda;
      Event& e = ev[i];
      if (e.tcol < kInf) e.tcol = (e.tcol - t0) * inv;
      if (e.tcross < kInf) e.tcross = (e.tcross - t0) * inv;
      if (e.tlc > -kInf) e.tlc = (e.tlc - t0) * inv;
    }
    // Remove the centre-of-mass velocity left by round-off: momentum is conserved exactly
    // by the dynamics, so rescaling would otherwise amplify it as exp(zeta* s / 2).
    double P[D] = {}, M = 0;
    for (int i = 0; i < N; ++i) {
      double m = mass[hot[i].coll & 1u];
      M += m;
      for (int k = 0; k < D; ++k) P[k] += m * hot[i].v[k];
    }
    for (int k = 0; k < D; ++k) P[k] /= M;
    // Pair event times are Galilean invariant; cell crossings are recomputed.
    for (int i = 0; i < N; ++i) {
      for (int k = 0; k < D; ++k) hot[i].v[k] -= P[k];
      crossing_time(i);
    }
    s_acc = s_now();
    t_rate = 0;
    t_now = 0;
    tphys_anchor = tp;
    tau_anchor = 0;
    lambda = 1.0;
    recompute_energy();
    ++cnt.renormalisations;
    if (sort_every > 0 && cnt.renormalisations % (uint64_t)sort_every == 0) sort_by_cell();
    build_queue(false);
  }

  // Permute the storage so particles of one cell are contiguous and cells are in index
  // order (counting sort, stable in the old slot order: deterministic). O(N).
  void sort_by_cell() {
    std::vector<int32_t> cnt_c(ncell + 1, 0), order(N), inv(N);
    for (int i = 0; i < N; ++i) ++cnt_c[cell_of(i) + 1];
    for (int c = 0; c < ncell; ++c) cnt_c[c + 1] += cnt_c[c];
    for (int i = 0; i < N; ++i) order[cnt_c[cell_of(i)]++] = i;  // order[new] = old
    for (int nw = 0; nw < N; ++nw) inv[order[nw]] = nw;
    permute(hot, order);
    permute(ev, order);
    permute(ident, order);
    for (int i = 0; i < N; ++i) {
      where[ident[i]] = i;
      if (ev[i].partner >= 0) ev[i].partner = inv[ev[i].partner];
    }
    std::fill(head.begin(), head.end(), -1);
    for (int i = N - 1; i >= 0; --i) cell_insert(i, cell_of(i));
    ++cnt.sorts;
  }
  template <class V>
  void permute(V& a, const std::vector<int32_t>& order) {
    V b(a.size());
    for (size_t i = 0; i < order.size(); ++i) b[i] = a[order[i]];
    a.swap(b);
  }

  // ------------------------------------------------------------------ state
  // Everything that determines the future, as one byte string.
  std::string state() const {
    std::string out;
    auto put = [&](const void* p, size_t nbytes) { out.append((const char*)p, nbytes); };
    uint64_t magic = 0x45444d4431ULL + (uint64_t)D, n = (uint64_t)N;
    put(&magic, 8);
    put(&n, 8);
    put(&L, 8);
    put(&nc, sizeof(nc));
    put(hot.data(), sizeof(Hot) * hot.size());
    put(ev.data(), sizeof(Event) * ev.size());
    put(head.data(), 4 * head.size());
    put(ident.data(), 4 * ident.size());
    double sc[] = {t_now, lambda, tphys_anchor, tau_anchor, s_acc, t_rate, rate, E_fluid,
                   rescale_T, t_sample, P.tc, virial, accum_log};
    put(sc, sizeof(sc));
    long long ic[] = {rescale_every, (long long)last_rescale_coll, (long long)last_renorm_coll,
                      (long long)wd_coll, (long long)wd_events, force_elastic ? 1LL : 0LL,
                      (long long)sort_every};
    put(ic, sizeof(ic));
    double wds = wd_s;
    put(&wds, 8);
    put(&cnt, sizeof(cnt));
    return out;
  }
  void set_state(const std::string& in) {
    size_t off = 0;
    auto get = [&](void* p, size_t nbytes) {
      if (off + nbytes > in.size()) throw std::invalid_argument("checkpoint state is truncated");
      std::memcpy(p, in.data() + off, nbytes);
      off += nbytes;
    };
    uint64_t magic, n;
    double Lr;
    int ncr;
    get(&magic, 8);
    get(&n, 8);
    get(&Lr, 8);
    get(&ncr, sizeof(ncr));
    if (magic != 0x45444d4431ULL + (uint64_t)D || n != (uint64_t)N || Lr != L || ncr != nc)
      throw std::invalid_argument("checkpoint state does not match this system "
                                  "(dimension, particle number, box or cells differ)");
    get(hot.data(), sizeof(Hot) * hot.size());
    get(ev.data(), sizeof(Event) * ev.size());
    get(head.data(), 4 * head.size());
    get(ident.data(), 4 * ident.size());
    for (int i = 0; i < N; ++i) {
      if (ident[i] < 0 || ident[i] >= N) throw std::invalid_argument("checkpoint state is corrupt");
      where[ident[i]] = i;
    }
    double sc[13];
    get(sc, sizeof(sc));
    t_now = sc[0];
    lambda = sc[1];
    tphys_anchor = sc[2];
    tau_anchor = sc[3];
    s_acc = sc[4];
    t_rate = sc[5];
    rate = sc[6];
    E_fluid = sc[7];
    rescale_T = sc[8];
    t_sample = sc[9];
    P.tc = sc[10];
    virial = sc[11];
    accum_log = sc[12];
    long long ic[7];
    get(ic, sizeof(ic));
    rescale_every = ic[0];
    last_rescale_coll = (uint64_t)ic[1];
    last_renorm_coll = (uint64_t)ic[2];
    wd_coll = (uint64_t)ic[3];
    wd_events = (uint64_t)ic[4];
    force_elastic = ic[5] != 0;
    sort_every = (int)ic[6];
    get(&wd_s, 8);
    get(&cnt, sizeof(cnt));
    if (off != in.size()) throw std::invalid_argument("checkpoint state has trailing bytes");
    // The queue is rebuilt from the saved keys; its pop order depends only on them.
    build_queue(false);
  }

  size_t bytes() const {
    return hot.capacity() * sizeof(Hot) + ev.capacity() * sizeof(Event) +
           head.capacity() * 4 +
           ident.capacity() * 4 + where.capacity() * 4 + queue.bytes();
  }

  // ------------------------------------------------------------------ public state
  Params P;
  int N;
  double L, w;
  int nc, ncell;
  std::vector<int32_t> cpart[D];
  std::vector<int32_t> nbr_idx[D];
  std::vector<double> nbr_sh;
  std::vector<double> bnd;
  bool multi;
  double sig[2][2], sig2[2][2], mass[2];
  Counters cnt;
  double t_now = 0, t_sample = 0;        // internal time tau
  double lambda = 1.0;                     // physical velocity = lambda * stored velocity
  double tphys_anchor = 0, tau_anchor = 0; // t_phys(tau) = anchor + (tau - tau_anchor) / lambda
  double s_acc = 0, t_rate = 0, rate = 0, E_fluid = 0;
  double virial = 0;       // sum over collisions of mu (1 + alpha) |g.n| r (physical units)
  double accum_log = 0;    // sum of ln(T_before / T_after) over periodic rescales
  bool force_elastic = false;
  long long rescale_every = 0;
  double rescale_T = 1.0;
  uint64_t last_rescale_coll = 0, last_renorm_coll = 0;
  uint64_t wd_coll = 0, wd_events = 0;
  double wd_s = 0;
  double bucket_events = 8.0;  // mean events per calendar bucket
  int renorm_every = 4;         // renormalise (and re-sort) every this many N collisions
  int sort_every = 1;       // sort storage every this many renormalisations (0: never)
  // Particle records beyond the last-level cache: the deeper prefetch pipeline pays off.
  static constexpr size_t kLargeBytes = size_t(16) << 20;
  bool large = false;

 private:
  hvector<Hot> hot;
  // Storage is re-sorted by cell for cache locality: ident[slot] = particle id (input order),
  // where[id] = slot. Everything visible from outside uses ids.
  std::vector<int32_t> ident, where;
  hvector<Event> ev;
  hvector<int32_t> head;
  Calendar queue;

  inline double sigma(int i, int j) const {
    return multi ? sig[hot[i].coll & 1u][hot[j].coll & 1u] : sig[0][0];
  }
  inline void pos_at(int i, double t, double* x) const {
    const Hot& h = hot[i];
    double dt = t - h.t;
    for (int k = 0; k < D; ++k) x[k] = h.x[k] + h.v[k] * dt;
  }
  inline void sync(int i, double t) {
    Hot& h = hot[i];
    double dt = t - h.t;
    if (dt != 0.0)
      for (int k = 0; k < D; ++k) h.x[k] += h.v[k] * dt;
    h.t = t;
  }
  inline int cell_of(int i) const {
    int c = 0;
    for (int k = 0; k < D; ++k) c += cpart[k][ev[i].cc[k]];
    return c;
  }
  inline void cell_insert(int i, int c) {
    int h = head[c];
    hot[i].next = h;
    ev[i].cprev = -1;
    if (h >= 0) ev[h].cprev = i;
    head[c] = i;
  }
  inline void cell_remove(int i, int c) {
    int p = ev[i].cprev, nx = hot[i].next;
    if (p >= 0)
      hot[p].next = nx;
    else
      head[c] = nx;
    if (nx >= 0) ev[nx].cprev = p;
  }

  void recompute_energy() {
    double e = 0;
    for (int i = 0; i < P.n_fluid; ++i) {
      double v2 = 0;
      for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
      e += v2;
    }
    E_fluid = 0.5 * mass[0] * e;
    update_rate();
  }
  inline void update_rate() {
    double T = 2.0 * E_fluid / (D * (double)P.n_fluid);
    rate = T > 0 ? P.number_density * std::sqrt(2.0 * T) : 0.0;
  }

  // Neighbour cell tables of particle i: index and periodic shift per axis and offset.
  inline void neighbour_tables(int i, int idx[D][3], double sh[D][3]) const {
    for (int k = 0; k < D; ++k) {
      const int c3 = 3 * ev[i].cc[k];
      for (int o = 0; o < 3; ++o) {
        idx[k][o] = nbr_idx[k][c3 + o];
        sh[k][o] = nbr_sh[c3 + o];
      }
    }
  }
  template <class F>
  inline void for_each_neighbour_cell(const int idx[D][3], const double sh[D][3], F&& f) const {
    double s[D];
    if constexpr (D == 3) {
      for (int oz = 0; oz < 3; ++oz) {
        s[2] = sh[2][oz];
        int bz = idx[2][oz];
        for (int oy = 0; oy < 3; ++oy) {
          s[1] = sh[1][oy];
          int by = bz + idx[1][oy];
          for (int ox = 0; ox < 3; ++ox) {
            s[0] = sh[0][ox];
            f(by + idx[0][ox], s);
          }
        }
      }
    } else {
      for (int oy = 0; oy < 3; ++oy) {
        s[1] = sh[1][oy];
        int by = idx[1][oy];
        for (int ox = 0; ox < 3; ++ox) {
          s[0] = sh[0][ox];
          f(by + idx[0][ox], s);
        }
      }
    }
  }

  // Earliest collision of i (synced at t) after t with the particles of the given cells
  // (first particle of each list and its periodic shift). Pass 1 walks the lists and keeps,
  // branch-free, the pairs that approach (b < 0), hit or overlap, and may beat the best time
  // known on entry (t >= c / (-2b)); pass 2 takes the cancellation-free root of the kept
  // pairs in list order (strict <: the first found wins ties). i itself (synced at t, so
  // r = g = 0) has b = 0 and is rejected. Everything of i lives in locals: nothing the
  // loop stores can alias it, so it stays in registers.
  static constexpr int kKeep = 32;
  struct Kept {
    double b[kKeep], c[kKeep], d[kKeep];
    int32_t j[kKeep];
  };
  static inline void roots(const Kept& K, int nk, double& bd, int& bj) {
    for (int u = 0; u < nk; ++u) {
      const double cq = K.c[u];
      // Overlapping (c <= 0, round-off) and approaching: now.
      const double tt = cq > 0 ? cq / (-K.b[u] + std::sqrt(K.d[u])) : 0.0;
      const bool lt = tt < bd;
      bd = lt ? tt : bd;
      bj = lt ? K.j[u] : bj;
    }
  }
  template <bool Multi, bool Shifted>
  inline void scan_cells_t(const Hot& hi, const int* first, const double (*shift)[D], int nl,
                           double t, double& best_dt, int& best_j) const {
    Kept K;
    int nk = 0;
    double xi[D], vi[D];
    for (int k = 0; k < D; ++k) {
      xi[k] = hi.x[k];
      vi[k] = hi.v[k];
    }
    const double s00 = sig2[0][0];
    const int si = hi.coll & 1u;
    const double lim = -2.0 * best_dt;
    double bd = best_dt;
    int bj = best_j;
    const Hot* const H = hot.data();
    // One flat loop over all candidates (cell after cell, each list in order) whose only
    // branch is the loop exit: per-cell loops would mispredict at every short list's end.
    int a = 0;
    int j = first[0];  // non-empty cells only, then first[nl] == -1
    while (j >= 0) {
      const Hot& hj = H[j];
      double xs[D];  // i seen from this cell's periodic image
      for (int k = 0; k < D; ++k) xs[k] = Shifted ? xi[k] - shift[a][k] : xi[k];
      const double dtj = t - hj.t;
      double b = 0, rr = 0, gg = 0;
      for (int k = 0; k < D; ++k) {
        const double r = hj.x[k] + hj.v[k] * dtj - xs[k];
        const double g = hj.v[k] - vi[k];
        b += r * g;
        rr += r * r;
        gg += g * g;
      }
      const double cq = rr - (Multi ? sig2[si][hj.coll & 1u] : s00);
      const double disc = b * b - gg * cq;
      // Approaching, hitting (or overlapping) and possibly before the best time so far
      // (t >= c / (-2b)). i itself has r = g = 0, so b = 0 rejects it.
      const bool ok = (b < 0.0) & (cq < lim * b) & ((disc > 0.0) | (cq <= 0.0));
      K.b[nk] = b;
      K.c[nk] = cq;
      K.d[nk] = disc;
      K.j[nk] = j;
      nk += ok;
      // Next candidate: the list's next, or the first of the next cell (-1 after the last).
      const int nx = hj.next;
      const int end = nx < 0;
      a += end;
      j = end ? first[a] : nx;  // first[nl] == -1
      if (__builtin_expect(nk == kKeep, 0)) {
        roots(K, nk, bd, bj);
        nk = 0;
      }
    }
    roots(K, nk, bd, bj);
    best_dt = bd;
    best_j = bj;
  }
  // shifted: some of the cells are periodic images (i is in an edge cell); otherwise the
  // shifts are not even written.
  inline void scan_cells(const Hot& hi, const int* first, const double (*shift)[D], int nl,
                         bool shifted, double t, double& best_dt, int& best_j) const {
    if (multi) {
      if (shifted)
        scan_cells_t<true, true>(hi, first, shift, nl, t, best_dt, best_j);
      else
        scan_cells_t<true, false>(hi, first, shift, nl, t, best_dt, best_j);
    } else {
      if (shifted)
        scan_cells_t<false, true>(hi, first, shift, nl, t, best_dt, best_j);
      else
        scan_cells_t<false, false>(hi, first, shift, nl, t, best_dt, best_j);
    }
  }
  // True when i's cell is not on the box surface: no neighbour cell is a periodic image.
  inline bool interior(int i) const {
    bool in = true;
    for (int k = 0; k < D; ++k) in &= (unsigned)(ev[i].cc[k] - 1) < (unsigned)(nc - 2);
    return in;
  }

  // Branch-free: the signs of the velocity components are random, so branches on them
  // mispredict about half the time. Ties go to the lowest axis.
  inline void crossing_time(int i) {
    const Hot& h = hot[i];
    double best = kInf;
    int dir = -1;
    for (int k = 0; k < D; ++k) {
      const double v = h.v[k];
      const int up = v > 0;
      double tk = (bnd[ev[i].cc[k] + up] - h.x[k]) / v;
      tk = tk > 0 ? tk : 0.0;
      tk = v != 0.0 ? tk : kInf;
      const int lt = tk < best;
      best = std::min(tk, best);
      dir += (2 * k + up - dir) * lt;  // select without a branch
    }
    ev[i].tcross = h.t + best;
    ev[i].cdir = dir;
  }

  // Non-empty neighbour cells of a particle: first particle of each list and its shift.
  static constexpr int kNC = D == 3 ? 27 : 9;
  struct Gathered {
    int first[kNC + 1];     // non-empty cells, then -1
    double shift[kNC][D];  // written only when shifted
    int m;
    bool shifted;
  };
  // Phase 1 of a full scan: gather the non-empty cells (branch-free) and prefetch their
  // first particle, so that the memory latencies overlap.
  inline void gather(int i, Gathered& g) const {
    int idx[D][3];
    double sh[D][3];
    neighbour_tables(i, idx, sh);
    g.shifted = !interior(i);
    if (g.shifted)
      gather_t<true>(i, idx, sh, g);
    else
      gather_t<false>(i, idx, sh, g);
  }
  // Append cell c (periodic shift s) to a gather list when it is not empty, and prefetch
  // its first particle. Branch-free (an empty cell prefetches slot 0 and is overwritten by
  // the next): a branch on head < 0 mispredicts about every other cell.
  template <bool Shifted>
  inline void gather_cell(int c, const double* s, int* first, double (*shift)[D],
                          int& m) const {
    const int h = head[c];
    first[m] = h;
    if constexpr (Shifted)
      for (int k = 0; k < D; ++k) shift[m][k] = s[k];
    __builtin_prefetch(&hot[h & ~(h >> 31)]);
    m += h >= 0;
  }
  template <bool Shifted>
  inline void gather_t(int i, const int idx[D][3], const double sh[D][3], Gathered& g) const {
    int m = 0;
    for_each_neighbour_cell(idx, sh, [&](int c, const double* s) {
      gather_cell<Shifted>(c, s, g.first, g.shift, m);
    });
    g.first[m] = -1;  // end marker for the scan
    g.m = m;
  }
  // Phase 2: earliest collision with the gathered particles, then schedule.
  // queued: i still holds a queue entry (a collision partner); otherwise it was popped or
  // the queue is new. Known at every call site, so the queue needs no "is it in?" branch.
  template <bool queued = false>
  inline void predict_gathered(int i, double t, const Gathered& g) {
    const Hot& hi = hot[i];
    double best_dt = kInf;
    int best_j = -1;
    scan_cells(hi, g.first, g.shift, g.m, g.shifted, t, best_dt, best_j);
    Event& e = ev[i];
    if (best_j >= 0) {
      e.tcol = t + best_dt;
      e.partner = best_j;
      e.pcoll = hot[best_j].coll;
    } else {
      e.tcol = kInf;
      e.partner = -1;
    }
    crossing_time(i);
    ++cnt.full_scans;
    if constexpr (queued)
      queue.update(i, std::min(e.tcol, e.tcross));
    else
      queue.insert(i, std::min(e.tcol, e.tcross));
  }
  // Full prediction for i, synced at t.
  void predict_full(int i, double t) {
    Gathered g;
    gather(i, g);
    predict_gathered(i, t, g);
  }

  void build_queue(bool predict) {
    // Bucket width: a few events per bucket; the year spans a few event times per particle.
    double T = 2.0 * E_fluid / (D * (double)P.n_fluid);
    double vbar = std::sqrt(std::max(T, 1e-300) / mass[0]);
    double tau_cross = w / (vbar * 1.6);
    double tau_coll = 1.0 / (P.number_density * 4.0 * vbar + 1e-300);
    double tau = 1.0 / (1.0 / tau_cross + 1.0 / tau_coll);
    double dt = bucket_events * tau / N;
    if (!(dt > 0) || !std::isfinite(dt)) dt = 1.0;
    long long nb = std::max(64LL, (long long)N / 2);
    int lg = 0;
    while ((1LL << lg) < nb && lg < 26) ++lg;
    queue.init(N, lg, dt, t_now);
    queue.set_prefetch(0, hot.data(), sizeof(Hot));
    queue.set_prefetch(1, ev.data(), sizeof(Event));
    if (predict) {
      for (int i = 0; i < N; ++i) {
        sync(i, t_now);
        predict_full(i, t_now);
      }
    } else {
      for (int i = 0; i < N; ++i) queue.insert(i, std::min(ev[i].tcol, ev[i].tcross));
    }
  }

  // ------------------------------------------------------------------ events
  // Rows of the 3^D neighbour cells (one prefetch per row of three cells).
  inline void prefetch_heads(int i) const {
    const int* nx = &nbr_idx[0][3 * ev[i].cc[0]];
    const int* ny = &nbr_idx[1][3 * ev[i].cc[1]];
    if constexpr (D == 3) {
      const int* nz = &nbr_idx[2][3 * ev[i].cc[2]];
      for (int oz = 0; oz < 3; ++oz)
        for (int oy = 0; oy < 3; ++oy) {
          const int b = ny[oy] + nz[oz];
          __builtin_prefetch(&head[b + nx[0]]);
          __builtin_prefetch(&head[b + nx[2]]);
        }
    } else {
      for (int oy = 0; oy < 3; ++oy) {
        __builtin_prefetch(&head[ny[oy] + nx[0]]);
        __builtin_prefetch(&head[ny[oy] + nx[2]]);
      }
    }
  }
  // The cells whose heads particle i's next event reads, given to f (first the one that
  // i is in or enters): for a cell crossing the new cell and the slab beyond it (offset 2
  // along the crossing axis from the old cell, 1 in the others), else the 3^D neighbours.
  template <class F>
  inline void for_each_event_cell(int i, F&& f) const {
    const Event& e = ev[i];
    if (e.tcross <= e.tcol) {
      const int k = e.cdir >> 1, up = e.cdir & 1;
      int c1 = e.cc[k] + 2 * up - 1, c2 = e.cc[k] + 4 * up - 2;
      c1 += nc * ((c1 < 0) - (c1 >= nc));
      c2 += nc * ((c2 < 0) - (c2 >= nc));
      int rest = 0;
      for (int a = 0; a < D; ++a) rest += a == k ? 0 : cpart[a][e.cc[a]];
      f(rest + cpart[k][c1]);
      const int base = cpart[k][c2];
      if constexpr (D == 3) {
        const int a0 = k == 0 ? 1 : 0, a1 = k == 2 ? 1 : 2;
        const int* n0 = &nbr_idx[a0][3 * e.cc[a0]];
        const int* n1 = &nbr_idx[a1][3 * e.cc[a1]];
        for (int p = 0; p < 3; ++p)
          for (int q = 0; q < 3; ++q) f(base + n1[p] + n0[q]);
      } else {
        const int* n0 = &nbr_idx[1 - k][3 * e.cc[1 - k]];
        for (int q = 0; q < 3; ++q) f(base + n0[q]);
      }
    } else {
      f(cell_of(i));
      int idx[D][3];
      double sh[D][3];
      neighbour_tables(i, idx, sh);
      for_each_neighbour_cell(idx, sh, [&](int c, const double*) { f(c); });
    }
  }
  template <bool Large>
  inline void step(int i) {
    Event& e = ev[i];
    const double t = queue.key(i);
    queue.pop_top();
    // Request what the next event will touch, to overlap its memory latency with this one.
    // Software pipeline: the next event's own records were requested when its bucket
    // became current; now request its partner and the heads of the cells it will read.
    // One real load per array (touch) first: it brings in the TLB entry, without which the
    // prefetches are dropped (measured: no effect at all at N = 1e6 without it).
    // Small systems (in cache) skip both: their cost is not worth it there (-2 to -5% at
    // N = 1e4, +10 to +12% at N = 1e6).
    const int nx = queue.peek();
    if (nx >= 0 && !Large) {
      const Event& en = ev[nx];
      __builtin_prefetch(&hot[en.partner & ~(en.partner >> 31)]);  // no branch
      prefetch_heads(nx);
    } else if (nx >= 0) {
      const int pj = ev[nx].partner & ~(ev[nx].partner >> 31);  // no branch
      touch(&hot[pj]);
      touch(&ev[pj]);
      bool first = true;
      for_each_event_cell(nx, [&](int c) {
        if (first)
          touch(&head[c]);
        else
          __builtin_prefetch(&head[c]);
        first = false;
      });
    }
    ++cnt.events;
    t_now = t;
    if (e.tcross <= e.tcol) {
      do_crossing(i, t);
    } else {
      const int j = e.partner;
      if (hot[j].coll != e.pcoll) {
        ++cnt.invalid_events;
        sync(i, t);
        predict_full(i, t);
      } else {
        collide(i, j, t);
      }
    }
    if ((cnt.events & 0xFFF) == 0) watchdog();
  }

  void do_crossing(int i, double t) {
    ++cnt.cell_crossings;
    sync(i, t);
    Event& e = ev[i];
    const int k = e.cdir >> 1;
    const bool up = e.cdir & 1;
    Hot& h = hot[i];
    const int old_c = cell_of(i);
    int& ck = ev[i].cc[k];
    // Snap onto the boundary just crossed (the same numbers crossing_time used), without
    // branches on the direction: up into cell c + 1 (wall bnd[c + 1]), down into c - 1
    // (wall bnd[c]), wrapping periodically.
    {
      int nck = ck + (up ? 1 : -1);
      const int wrap_up = nck == nc, wrap_dn = nck < 0;
      nck += nc * (wrap_dn - wrap_up);
      ev[i].img[k] += wrap_up - wrap_dn;
      ck = nck;
      h.x[k] = bnd[nck + (up ? 0 : 1)];
    }
    cell_remove(i, old_c);
    cell_insert(i, cell_of(i));
    const bool valid = (e.partner < 0) | (hot[e.partner & ~(e.partner >> 31)].coll == e.pcoll);
    if (!valid) {
      predict_full(i, t);
      return;
    }
    // Scan only the newly exposed slab: offset +1 (up) or -1 (down) along axis k.
    int idx[D][3];
    double sh[D][3];
    neighbour_tables(i, idx, sh);
    const int o = up ? 2 : 0;
    double best_dt = e.tcol - t;  // +inf when there is no partner
    int best_j = -1;
    // Gather the slab's non-empty cells and prefetch their first particles, then scan.
    // (gather_cell's steps, written out: through the helper with a shift temporary this
    // path measured 6% slower at packing 0.1.)
    constexpr int NS = D == 3 ? 9 : 3;
    int first[NS + 1];
    double shift[NS][D];
    int m = 0;
    if constexpr (D == 3) {
      static constexpr int kOther[3][2] = {{1, 2}, {0, 2}, {0, 1}};
      const int* ax = kOther[k];  // the other two axes
      for (int p = 0; p < 3; ++p) {
        for (int q = 0; q < 3; ++q) {
          const int c = idx[k][o] + idx[ax[1]][p] + idx[ax[0]][q];
          const int hh = head[c];
          first[m] = hh;
          shift[m][k] = sh[k][o];
          shift[m][ax[1]] = sh[ax[1]][p];
          shift[m][ax[0]] = sh[ax[0]][q];
          __builtin_prefetch(&hot[hh & ~(hh >> 31)]);
          m += hh >= 0;
        }
      }
    } else {
      const int a = 1 - k;
      for (int q = 0; q < 3; ++q) {
        const int c = idx[k][o] + idx[a][q];
        const int hh = head[c];
        first[m] = hh;
        shift[m][k] = sh[k][o];
        shift[m][a] = sh[a][q];
        __builtin_prefetch(&hot[hh & ~(hh >> 31)]);
        m += hh >= 0;
      }
    }
    first[m] = -1;  // end marker for the scan
    scan_cells(h, first, shift, m, true, t, best_dt, best_j);
    ++cnt.slab_scans;
    if (best_j >= 0) {
      e.tcol = t + best_dt;
      e.partner = best_j;
      e.pcoll = hot[best_j].coll;
    }
    crossing_time(i);
    queue.insert(i, std::min(e.tcol, e.tcross));  // i was popped
  }

  void collide(int i, int j, double t) {
    sync(i, t);
    sync(j, t);
    Hot& a = hot[i];
    Hot& b = hot[j];
    // r = x_j - (x_i - shift) and g = v_j - v_i with exactly the arithmetic of scan_cells,
    // so "approaching" (r.g < 0) is decided identically here and in the prediction: a
    // popped overlapping pair can never loop at one instant.
    double r[D], g[D], r2 = 0, bb = 0;
    for (int k = 0; k < D; ++k) {
      const double d0 = b.x[k] - a.x[k];
      const double sk = d0 > 0.5 * L ? -L : (d0 < -0.5 * L ? L : 0.0);
      r[k] = b.x[k] - (a.x[k] - sk);
      g[k] = b.v[k] - a.v[k];
      bb += r[k] * g[k];
    }
    for (int k = 0; k < D; ++k) r2 += r[k] * r[k];
    if (!(bb < 0)) {
      // Round-off: no longer approaching. Nothing happens; re-predict i.
      ++cnt.receding_skip;
      predict_full(i, t);
      return;
    }
    const double rn = std::sqrt(r2);
    for (int k = 0; k < D; ++k) r[k] /= rn;  // unit vector from i to j
    // sigma-hat . g_ij of Eq. (2.1) (sigma-hat from j to i, g_ij = v_i - v_j): negative.
    double gn = bb / rn;
    if (!(gn < 0)) gn = -std::numeric_limits<double>::min();
    const int si = a.coll & 1u, sj = b.coll & 1u;
    const double mi = mass[si], mj = mass[sj];
    double al = P.alpha[si][sj];
    if (force_elastic) al = 1.0;
    {  // TC model, branch-free (it fires rarely, but the partner test is unpredictable)
      const double tcl = P.tc * lambda;
      const bool tc_el = (al < 1.0) & (P.tc > 0) &
                         ((t - ev[i].tlc < tcl) | (t - ev[j].tlc < tcl));
      al = tc_el ? 1.0 : al;
      cnt.tc_elastic += tc_el;
    }
    const double mu = mi * mj / (mi + mj);
    const double J = (1.0 + al) * mu * gn;  // momentum transfer (negative)
    double ei_old = 0, ej_old = 0, ei_new = 0, ej_new = 0;
    const bool mixed = si != sj;
    if (mixed) {
      for (int k = 0; k < D; ++k) {
        ei_old += a.v[k] * a.v[k];
        ej_old += b.v[k] * b.v[k];
      }
    }
    const double fi = J / mi, fj = J / mj;
    for (int k = 0; k < D; ++k) {  // r points from i to j, i.e. along -sigma-hat
      a.v[k] += fi * r[k];
      b.v[k] -= fj * r[k];
    }
    a.coll += 2;
    b.coll += 2;
    ev[i].tlc = t;
    ev[j].tlc = t;
    ++cnt.collisions;
    virial += -J * rn * lambda;
    // Fluid kinetic energy and the s clock.
    double dE = 0;
    if (!mixed) {
      if (si == 0 && al < 1.0) dE = -0.5 * mu * (1.0 - al * al) * gn * gn;  // Sec. 2
    } else {
      for (int k = 0; k < D; ++k) {
        ei_new += a.v[k] * a.v[k];
        ej_new += b.v[k] * b.v[k];
      }
      dE = si == 0 ? 0.5 * mi * (ei_new - ei_old) : 0.5 * mj * (ej_new - ej_old);
    }
    if (dE != 0.0) {
      s_acc += rate * (t - t_rate);
      t_rate = t;
      E_fluid += dE;
      update_rate();
    }
    Gathered gi, gj;
    gather(i, gi);
    gather(j, gj);
    predict_gathered(i, t, gi);
    predict_gathered<true>(j, t, gj);
    if (rescale_every > 0 && cnt.collisions - last_rescale_coll >= (uint64_t)rescale_every) {
      last_rescale_coll = cnt.collisions;
      double T0 = lambda * lambda * 2.0 * E_fluid / (D * (double)P.n_fluid);
      if (!(T0 > 0) || !std::isfinite(T0)) throw CollapseError("fluid temperature is zero");
      accum_log += std::log(T0 / rescale_T);
      scale_velocities(std::sqrt(rescale_T / T0));
    }
    if (cnt.collisions - last_renorm_coll >= (uint64_t)renorm_every * (uint64_t)N) {
      last_renorm_coll = cnt.collisions;
      renormalise();
    }
  }


  void watchdog() {
    // Collapse: collisions per particle per unit s far beyond anything a fluid can do.
    uint64_t de = cnt.events - wd_events;
    if (de < (uint64_t)(16 * (uint64_t)N)) return;
    double s = s_now();
    double dcoll = 2.0 * (double)(cnt.collisions - wd_coll) / N;
    double ds = s - wd_s;
    if (!std::isfinite(s) || !std::isfinite(t_now))
      throw CollapseError("time or s clock is no longer finite");
    if (dcoll > 1.0 && dcoll > P.collapse_ratio * ds)
      throw CollapseError("inelastic collapse: " + std::to_string(dcoll) +
                          " collisions per particle while s advanced by " + std::to_string(ds) +
                          "; use a larger tc_model or alpha closer to 1");
    if (dcoll == 0.0 && ds == 0.0)
      throw CollapseError("no progress: neither collisions nor time advance");
    wd_events = cnt.events;
    wd_coll = cnt.collisions;
    wd_s = s;
  }
};

}  // namespace edmd
