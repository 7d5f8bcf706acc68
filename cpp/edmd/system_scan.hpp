// System<D>: collision prediction. Neighbour cells are gathered branch-free, then the
// pairs are tested branch-free; cell-crossing times. Included by system.hpp.
#pragma once

namespace edmd {

template <int D>
inline void System<D>::roots(const Kept& K, int nk, double& bd, int& bj) {
  for (int u = 0; u < nk; ++u) {
    const double cq = K.c[u];
    // Overlapping (c <= 0, round-off) and approaching: now.
    const double tt = cq > 0 ? cq / (-K.b[u] + std::sqrt(K.d[u])) : 0.0;
    const bool lt = tt < bd;
    bd = lt ? tt : bd;
    bj = lt ? K.j[u] : bj;
  }
}

template <int D>
template <bool Multi, bool Shifted>
inline void System<D>::scan_cells_t(const Hot& hi, const int* first, const double (*shift)[D],
                         double t, double& best_dt, int& best_j) const {
  Kept K;
  int nk = 0;
  double xi[D], vi[D];
  for (int k = 0; k < D; ++k) {
    xi[k] = hi.x[k];
    vi[k] = hi.v[k];
  }
  const double s00 = sigma2_[0][0];
  const int si = hi.counter & 1u;
  const double lim = -2.0 * best_dt;
  double bd = best_dt;
  int bj = best_j;
  const Hot* const H = hot.data();
  // One flat loop over all candidates (cell after cell, each list in order) whose only
  // branch is the loop exit: per-cell loops would mispredict at every short list's end.
  int a = 0;
  int j = first[0];  // non-empty cells only, then -1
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
    const double cq = rr - (Multi ? sigma2_[si][hj.counter & 1u] : s00);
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
    const int nx = hj.cell_next;
    const int end = nx < 0;
    a += end;
    j = end ? first[a] : nx;  // -1 after the last cell
    if (__builtin_expect(nk == kKeep, 0)) {
      roots(K, nk, bd, bj);
      nk = 0;
    }
  }
  roots(K, nk, bd, bj);
  best_dt = bd;
  best_j = bj;
}

template <int D>
inline void System<D>::scan_cells(const Hot& hi, const int* first, const double (*shift)[D],
                       bool shifted, double t, double& best_dt, int& best_j) const {
  if (has_impurities_) {
    if (shifted)
      scan_cells_t<true, true>(hi, first, shift, t, best_dt, best_j);
    else
      scan_cells_t<true, false>(hi, first, shift, t, best_dt, best_j);
  } else {
    if (shifted)
      scan_cells_t<false, true>(hi, first, shift, t, best_dt, best_j);
    else
      scan_cells_t<false, false>(hi, first, shift, t, best_dt, best_j);
  }
}

template <int D>
inline void System<D>::crossing_time(int i) {
  const Hot& h = hot[i];
  double best = kInf;
  int dir = -1;
  for (int k = 0; k < D; ++k) {
    const double v = h.v[k];
    const int up = v > 0;
    double tk = (grid_.wall(ev[i].cell[k] + up) - h.x[k]) / v;
    tk = tk > 0 ? tk : 0.0;
    tk = v != 0.0 ? tk : kInf;
    const int lt = tk < best;
    best = std::min(tk, best);
    dir += (2 * k + up - dir) * lt;  // select without a branch
  }
  ev[i].t_crossing = h.t + best;
  ev[i].crossing_dir = dir;
}

template <int D>
inline void System<D>::gather(int i, Gathered& g) const {
  int idx[D][3];
  double sh[D][3];
  neighbour_tables(i, idx, sh);
  g.shifted = !grid_.interior(ev[i].cell);
  if (g.shifted)
    gather_t<true>(idx, sh, g);
  else
    gather_t<false>(idx, sh, g);
}

template <int D>
template <bool Shifted>
inline void System<D>::gather_cell(int c, const double* s, int* first, double (*shift)[D],
                        int& m) const {
  const int h = grid_.head(c);
  first[m] = h;
  if constexpr (Shifted)
    for (int k = 0; k < D; ++k) shift[m][k] = s[k];
  __builtin_prefetch(&hot[h & ~(h >> 31)]);
  m += h >= 0;
}

template <int D>
template <bool Shifted>
inline void System<D>::gather_t(const int idx[D][3], const double sh[D][3], Gathered& g) const {
  int m = 0;
  CellGrid<D>::for_each_neighbour_cell(idx, sh, [&](int c, const double* s) {
    gather_cell<Shifted>(c, s, g.first, g.shift, m);
  });
  g.first[m] = -1;  // end marker for the scan
  g.m = m;
}

template <int D>
template <bool queued>
inline void System<D>::predict_gathered(int i, double t, const Gathered& g) {
  const Hot& hi = hot[i];
  double best_dt = kInf;
  int best_j = -1;
  scan_cells(hi, g.first, g.shift, g.shifted, t, best_dt, best_j);
  Event& e = ev[i];
  if (best_j >= 0) {
    e.t_collision = t + best_dt;
    e.partner = best_j;
    e.partner_counter = hot[best_j].counter;
  } else {
    e.t_collision = kInf;
    e.partner = -1;
  }
  crossing_time(i);
  ++counters_.full_scans;
  if constexpr (queued)
    queue_.update(i, std::min(e.t_collision, e.t_crossing));
  else
    queue_.insert(i, std::min(e.t_collision, e.t_crossing));
}

template <int D>
inline void System<D>::predict_full(int i, double t) {
  Gathered g;
  gather(i, g);
  predict_gathered(i, t, g);
}

}  // namespace edmd
