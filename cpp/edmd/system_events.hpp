// System<D>: the event loop (pop, prefetch the next event, then a cell crossing, an
// invalidated prediction or a collision, Eq. 2.1). Included by system.hpp.
#pragma once

namespace edmd {

template <int D>
inline long long System<D>::advance_collisions(long long ncoll, long long max_events) {
  return deep_prefetch_ ? advance_collisions_t<true>(ncoll, max_events)
                        : advance_collisions_t<false>(ncoll, max_events);
}

template <int D>
inline bool System<D>::advance_to_s(double s_target, long long max_events) {
  return deep_prefetch_ ? advance_to_s_t<true>(s_target, max_events)
                        : advance_to_s_t<false>(s_target, max_events);
}

template <int D>
template <bool Large>
inline long long System<D>::advance_collisions_t(long long ncoll, long long max_events) {
  uint64_t target = counters_.collisions + (uint64_t)std::max(0LL, ncoll);
  uint64_t ev0 = counters_.events;
  while (counters_.collisions < target && (long long)(counters_.events - ev0) < max_events) {
    int i = queue_.top();
    if (i < 0) throw CollapseError("no events left: all particles are at rest");
    step<Large>(i);
  }
  return (long long)(counters_.collisions - (target - (uint64_t)std::max(0LL, ncoll)));
}

template <int D>
template <bool Large>
inline bool System<D>::advance_to_s_t(double s_target, long long max_events) {
  uint64_t ev0 = counters_.events;
  for (;;) {
    int i = queue_.top();
    double tn = i >= 0 ? queue_.key(i) : kInf;
    double s_next = clock_.s_at(tn);
    if (s_next >= s_target) {
      if (!(clock_.rate() > 0)) throw CollapseError("the s clock does not advance (T = 0)");
      double ts = clock_.tau_at_s(s_target);
      if (ts > tn) ts = tn;
      if (ts < tau_now_) ts = tau_now_;
      tau_sample_ = ts;
      return true;
    }
    if ((long long)(counters_.events - ev0) >= max_events) return false;
    step<Large>(i);
  }
}

template <int D>
inline void System<D>::prefetch_heads(int i) const {
  const int* nx = grid_.neighbour_parts(0, ev[i].cell[0]);
  const int* ny = grid_.neighbour_parts(1, ev[i].cell[1]);
  if constexpr (D == 3) {
    const int* nz = grid_.neighbour_parts(2, ev[i].cell[2]);
    for (int oz = 0; oz < 3; ++oz)
      for (int oy = 0; oy < 3; ++oy) {
        const int b = ny[oy] + nz[oz];
        __builtin_prefetch(grid_.head_address(b + nx[0]));
        __builtin_prefetch(grid_.head_address(b + nx[2]));
      }
  } else {
    for (int oy = 0; oy < 3; ++oy) {
      __builtin_prefetch(grid_.head_address(ny[oy] + nx[0]));
      __builtin_prefetch(grid_.head_address(ny[oy] + nx[2]));
    }
  }
}

template <int D>
template <class F>
inline void System<D>::for_each_event_cell(int i, F&& f) const {
  const Event& e = ev[i];
  if (e.t_crossing <= e.t_collision) {
    const int nc = grid_.per_side();
    const int k = e.crossing_dir >> 1, up = e.crossing_dir & 1;
    int c1 = e.cell[k] + 2 * up - 1, c2 = e.cell[k] + 4 * up - 2;
    c1 += nc * ((c1 < 0) - (c1 >= nc));
    c2 += nc * ((c2 < 0) - (c2 >= nc));
    int rest = 0;
    for (int a = 0; a < D; ++a) rest += a == k ? 0 : grid_.axis_part(a, e.cell[a]);
    f(rest + grid_.axis_part(k, c1));
    const int base = grid_.axis_part(k, c2);
    if constexpr (D == 3) {
      const int a0 = k == 0 ? 1 : 0, a1 = k == 2 ? 1 : 2;
      const int* n0 = grid_.neighbour_parts(a0, e.cell[a0]);
      const int* n1 = grid_.neighbour_parts(a1, e.cell[a1]);
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q) f(base + n1[p] + n0[q]);
    } else {
      const int* n0 = grid_.neighbour_parts(1 - k, e.cell[1 - k]);
      for (int q = 0; q < 3; ++q) f(base + n0[q]);
    }
  } else {
    f(cell_of(i));
    int idx[D][3];
    double sh[D][3];
    neighbour_tables(i, idx, sh);
    CellGrid<D>::for_each_neighbour_cell(idx, sh, [&](int c, const double*) { f(c); });
  }
}

template <int D>
template <bool Large>
inline void System<D>::prefetch_next_event() {
  // The next event's own records were requested when its bucket became current; request
  // its partner and the heads of the cells it will read. Beyond the cache one real load
  // per array (touch) goes first, then prefetches; in cache both are skipped (they cost
  // more than they save there). See docs/engine-internals.md.
  const int nx = queue_.peek();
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
        touch(grid_.head_address(c));
      else
        __builtin_prefetch(grid_.head_address(c));
      first = false;
    });
  }
}

template <int D>
template <bool Large>
inline void System<D>::step(int i) {
  Event& e = ev[i];
  const double t = queue_.key(i);
  queue_.pop_top();
  prefetch_next_event<Large>();  // overlap its memory latency with this event
  ++counters_.events;
  tau_now_ = t;
  if (e.t_crossing <= e.t_collision) {
    do_crossing(i, t);
  } else {
    const int j = e.partner;
    if (hot[j].counter != e.partner_counter) {
      ++counters_.invalid_events;
      sync(i, t);
      predict_full(i, t);
    } else {
      collide(i, j, t);
    }
  }
  if ((counters_.events & 0xFFF) == 0) check_collapse();
}

template <int D>
inline int System<D>::gather_slab(int k, int o, const int idx[D][3], const double sh[D][3],
                                  int* first, double (*shift)[D]) const {
  // gather_cell's steps written out: through it, with a shift temporary, this path is
  // slower (docs/engine-internals.md).
  int m = 0;
  if constexpr (D == 3) {
    static constexpr int kOther[3][2] = {{1, 2}, {0, 2}, {0, 1}};
    const int* ax = kOther[k];  // the other two axes
    for (int p = 0; p < 3; ++p) {
      for (int q = 0; q < 3; ++q) {
        const int c = idx[k][o] + idx[ax[1]][p] + idx[ax[0]][q];
        const int hh = grid_.head(c);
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
      const int hh = grid_.head(c);
      first[m] = hh;
      shift[m][k] = sh[k][o];
      shift[m][a] = sh[a][q];
      __builtin_prefetch(&hot[hh & ~(hh >> 31)]);
      m += hh >= 0;
    }
  }
  first[m] = -1;  // end marker for the scan
  return m;
}

template <int D>
inline void System<D>::do_crossing(int i, double t) {
  ++counters_.cell_crossings;
  sync(i, t);
  Event& e = ev[i];
  const int k = e.crossing_dir >> 1;
  const bool up = e.crossing_dir & 1;
  Hot& h = hot[i];
  const int old_c = cell_of(i);
  int& ck = ev[i].cell[k];
  // Snap onto the wall just crossed (the same numbers crossing_time used), without
  // branches on the direction: up into cell c + 1 (wall c + 1), down into c - 1 (wall c),
  // wrapping periodically.
  {
    const int nc = grid_.per_side();
    int nck = ck + (up ? 1 : -1);
    const int wrap_up = nck == nc, wrap_dn = nck < 0;
    nck += nc * (wrap_dn - wrap_up);
    ev[i].image[k] += wrap_up - wrap_dn;
    ck = nck;
    h.x[k] = grid_.wall(nck + (up ? 0 : 1));
  }
  grid_.remove(i, old_c, links());
  grid_.insert(i, cell_of(i), links());
  const bool valid =
      (e.partner < 0) | (hot[e.partner & ~(e.partner >> 31)].counter == e.partner_counter);
  if (!valid) {
    predict_full(i, t);
    return;
  }
  // The stored best collision is still valid: scan only the newly exposed slab.
  int idx[D][3];
  double sh[D][3];
  neighbour_tables(i, idx, sh);
  double best_dt = e.t_collision - t;  // +inf when there is no partner
  int best_j = -1;
  constexpr int NS = D == 3 ? 9 : 3;
  int first[NS + 1];
  double shift[NS][D];
  gather_slab(k, up ? 2 : 0, idx, sh, first, shift);
  scan_cells(h, first, shift, true, t, best_dt, best_j);
  ++counters_.slab_scans;
  if (best_j >= 0) {
    e.t_collision = t + best_dt;
    e.partner = best_j;
    e.partner_counter = hot[best_j].counter;
  }
  crossing_time(i);
  queue_.insert(i, std::min(e.t_collision, e.t_crossing));  // i was popped
}

template <int D>
inline bool System<D>::contact(const Hot& a, const Hot& b, double* unit, double& rn,
                               double& gn) const {
  // r = x_j - (x_i - shift) and g = v_j - v_i with exactly the arithmetic of scan_cells,
  // so "approaching" (r.g < 0) is decided identically here and in the prediction: a
  // popped overlapping pair can never loop at one instant.
  const double L = box_;
  double r2 = 0, bb = 0;
  for (int k = 0; k < D; ++k) {
    const double d0 = b.x[k] - a.x[k];
    const double sk = d0 > 0.5 * L ? -L : (d0 < -0.5 * L ? L : 0.0);
    unit[k] = b.x[k] - (a.x[k] - sk);
    bb += unit[k] * (b.v[k] - a.v[k]);
  }
  for (int k = 0; k < D; ++k) r2 += unit[k] * unit[k];
  if (!(bb < 0)) return false;
  rn = std::sqrt(r2);
  for (int k = 0; k < D; ++k) unit[k] /= rn;
  gn = bb / rn;  // sigma-hat . g_ij of Eq. (2.1): negative
  if (!(gn < 0)) gn = -std::numeric_limits<double>::min();
  return true;
}

template <int D>
inline void System<D>::collide(int i, int j, double t) {
  sync(i, t);
  sync(j, t);
  Hot& a = hot[i];
  Hot& b = hot[j];
  double r[D], rn, gn;  // unit vector from i to j, distance, normal relative velocity
  if (!contact(a, b, r, rn, gn)) {
    // Round-off: no longer approaching. Nothing happens; re-predict i.
    ++counters_.receding_skip;
    predict_full(i, t);
    return;
  }
  const int si = a.counter & 1u, sj = b.counter & 1u;
  const double mi = mass_[si], mj = mass_[sj];
  double al = force_elastic_ ? 1.0 : alpha_[si][sj];
  bool tc_elastic;
  al = tc_model_.restitution(al, t, ev[i].t_last_collision, ev[j].t_last_collision,
                             clock_.lambda(), tc_elastic);
  counters_.tc_elastic += tc_elastic;
  double ei_old = 0, ej_old = 0, ei_new = 0, ej_new = 0;
  const bool mixed = si != sj;
  if (mixed) {
    for (int k = 0; k < D; ++k) {
      ei_old += a.v[k] * a.v[k];
      ej_old += b.v[k] * b.v[k];
    }
  }
  const double J = apply_collision_rule<D>(a.v, b.v, r, gn, mi, mj, al);
  a.counter += 2;
  b.counter += 2;
  ev[i].t_last_collision = t;
  ev[j].t_last_collision = t;
  ++counters_.collisions;
  virial_ += -J * rn * clock_.lambda();
  double dE = 0;  // fluid kinetic energy change
  if (!mixed) {
    if (si == 0 && al < 1.0) dE = collision_energy_change(mi, mj, al, gn);
  } else {
    for (int k = 0; k < D; ++k) {
      ei_new += a.v[k] * a.v[k];
      ej_new += b.v[k] * b.v[k];
    }
    dE = si == 0 ? 0.5 * mi * (ei_new - ei_old) : 0.5 * mj * (ej_new - ej_old);
  }
  if (dE != 0.0) {
    fluid_energy_ += dE;
    clock_.energy_changed(t, fluid_energy_);
  }
  Gathered gi, gj;
  gather(i, gi);
  gather(j, gj);
  predict_gathered(i, t, gi);
  predict_gathered<true>(j, t, gj);
  after_collision();
}

template <int D>
inline void System<D>::after_collision() {
  if (rescale_every_ > 0 &&
      counters_.collisions - last_rescale_collisions_ >= (uint64_t)rescale_every_) {
    last_rescale_collisions_ = counters_.collisions;
    const double lambda = clock_.lambda();
    double T0 = lambda * lambda * 2.0 * fluid_energy_ / (D * (double)n_fluid_);
    if (!(T0 > 0) || !std::isfinite(T0)) throw CollapseError("fluid temperature is zero");
    accum_log_ += std::log(T0 / rescale_T_);
    scale_velocities(std::sqrt(rescale_T_ / T0));
  }
  if (counters_.collisions - last_renormalise_collisions_ >=
      (uint64_t)renormalise_every_ * (uint64_t)n_) {
    last_renormalise_collisions_ = counters_.collisions;
    renormalise();
  }
}

}  // namespace edmd
