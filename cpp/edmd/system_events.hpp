// System<D>: the event loop (pop, prefetch the next event, then a cell crossing, an
// invalidated prediction or a collision, Eq. 2.1) and the collapse watchdog.
// Included by system.hpp.
#pragma once

namespace edmd {

template <int D>
inline long long System<D>::advance_collisions(long long ncoll, long long max_events) {
  return large ? advance_collisions_t<true>(ncoll, max_events)
               : advance_collisions_t<false>(ncoll, max_events);
}

template <int D>
inline bool System<D>::advance_to_s(double s_target, long long max_events) {
  return large ? advance_to_s_t<true>(s_target, max_events)
               : advance_to_s_t<false>(s_target, max_events);
}

template <int D>
template <bool Large>
inline long long System<D>::advance_collisions_t(long long ncoll, long long max_events) {
  uint64_t target = cnt.collisions + (uint64_t)std::max(0LL, ncoll);
  uint64_t ev0 = cnt.events;
  while (cnt.collisions < target && (long long)(cnt.events - ev0) < max_events) {
    int i = queue.top();
    if (i < 0) throw CollapseError("no events left: all particles are at rest");
    step<Large>(i);
  }
  return (long long)(cnt.collisions - (target - (uint64_t)std::max(0LL, ncoll)));
}

template <int D>
template <bool Large>
inline bool System<D>::advance_to_s_t(double s_target, long long max_events) {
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

template <int D>
inline void System<D>::prefetch_heads(int i) const {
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

template <int D>
template <class F>
inline void System<D>::for_each_event_cell(int i, F&& f) const {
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

template <int D>
template <bool Large>
inline void System<D>::step(int i) {
  Event& e = ev[i];
  const double t = queue.key(i);
  queue.pop_top();
  // Request what the next event will touch, to overlap its memory latency with this one.
  // Software pipeline: the next event's own records were requested when its bucket
  // became current; now request its partner and the heads of the cells it will read.
  // One real load per array (touch) first, then prefetches: prefetches alone measured no
  // effect at all at N = 1e6 (and -8% one event deeper). Not because prefetches fail on a
  // TLB miss: benchmarks/memory_probe.cpp shows they work across 4 kB pages on this CPU.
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

template <int D>
inline void System<D>::do_crossing(int i, double t) {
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
  scan_cells(h, first, shift, true, t, best_dt, best_j);
  ++cnt.slab_scans;
  if (best_j >= 0) {
    e.tcol = t + best_dt;
    e.partner = best_j;
    e.pcoll = hot[best_j].coll;
  }
  crossing_time(i);
  queue.insert(i, std::min(e.tcol, e.tcross));  // i was popped
}

template <int D>
inline void System<D>::collide(int i, int j, double t) {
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

template <int D>
inline void System<D>::watchdog() {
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

}  // namespace edmd
