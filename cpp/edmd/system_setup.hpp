// System<D>: construction, settings, rescaling, renormalisation, the cell sort and the
// queue build. Included by system.hpp (the class and its algorithm notes).
#pragma once

namespace edmd {

template <int D>
System<D>::System(const Params& p, const double* pos, const double* vel, const int* species, int n)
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

template <int D>
inline void System<D>::set_rescale(long long every_collisions, double T_target) {
  if (every_collisions < 0) throw std::invalid_argument("rescale interval must be >= 0");
  if (every_collisions > 0 && !(T_target > 0))
    throw std::invalid_argument("rescale target temperature must be > 0");
  rescale_every = every_collisions;
  rescale_T = T_target;
  last_rescale_coll = cnt.collisions;
}

template <int D>
inline void System<D>::set_tc(double tc) {
  if (!(tc >= 0) || !std::isfinite(tc)) throw std::invalid_argument("tc must be >= 0");
  P.tc = tc;
}

template <int D>
inline void System<D>::scale_velocities(double f) {
  if (!(f > 0) || !std::isfinite(f)) throw std::invalid_argument("scale factor must be > 0");
  tphys_anchor = phys_time(t_now);
  tau_anchor = t_now;
  lambda *= f;
  ++cnt.rescales;
}

template <int D>
inline double System<D>::rescale_temperature(double T) {
  if (!(T > 0) || !std::isfinite(T)) throw std::invalid_argument("temperature must be > 0");
  double T0 = temperature();
  if (!(T0 > 0)) throw CollapseError("fluid temperature is zero");
  double lr = std::log(T0 / T);
  scale_velocities(std::sqrt(T / T0));
  return lr;
}

template <int D>
inline void System<D>::renormalise() {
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

template <int D>
inline void System<D>::sort_by_cell() {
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

template <int D>
template <class V>
inline void System<D>::permute(V& a, const std::vector<int32_t>& order) {
  V b(a.size());
  for (size_t i = 0; i < order.size(); ++i) b[i] = a[order[i]];
  a.swap(b);
}

template <int D>
inline void System<D>::recompute_energy() {
  double e = 0;
  for (int i = 0; i < P.n_fluid; ++i) {
    double v2 = 0;
    for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
    e += v2;
  }
  E_fluid = 0.5 * mass[0] * e;
  update_rate();
}

template <int D>
inline void System<D>::build_queue(bool predict) {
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

}  // namespace edmd
