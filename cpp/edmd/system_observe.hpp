// System<D>: what can be read off a state (temperatures, positions, velocities,
// homogeneity monitors, the smallest gap) and the checkpoint byte string.
// Included by system.hpp.
#pragma once

namespace edmd {

template <int D>
inline double System<D>::species_v2_sum(int s, int* count) const {
  // By species, not by slot: sort_by_cell reorders storage, so after it the first
  // n_fluid_ slots hold impurities too (the species is the counter's low bit).
  double e = 0;
  int cnt = 0;
  for (int i = 0; i < n_; ++i) {
    if ((int)(hot[i].counter & 1u) != s) continue;
    double v2 = 0;
    for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
    e += v2;
    ++cnt;
  }
  if (count != nullptr) *count = cnt;
  return e;
}

template <int D>
inline double System<D>::fluid_v2_sum() const {
  return species_v2_sum(0, nullptr);
}

template <int D>
inline double System<D>::temperature() const {
  return clock_.lambda() * clock_.lambda() * mass_[0] * fluid_v2_sum() /
         (D * (double)n_fluid_);
}

template <int D>
inline double System<D>::species_temperature(int s) const {
  int cnt_s = 0;
  const double e = species_v2_sum(s, &cnt_s);
  if (cnt_s == 0) return std::nan("");
  return clock_.lambda() * clock_.lambda() * mass_[s] * e / (D * (double)cnt_s);
}

template <int D>
inline double System<D>::min_gap_ratio() const {
  double best = kInf;
  for (int i = 0; i < n_; ++i) {
    double xi[D];
    pos_at(i, tau_now_, xi);
    int idx[D][3];
    double sh[D][3];
    neighbour_tables(i, idx, sh);
    CellGrid<D>::for_each_neighbour_cell(idx, sh, [&](int c, const double* s) {
      for (int j = grid_.head(c); j >= 0; j = hot[j].cell_next) {
        if (j <= i) continue;
        double xj[D], r2 = 0;
        pos_at(j, tau_now_, xj);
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

template <int D>
inline void System<D>::tracer_positions(const int* idx, int m, double* out) const {
  for (int a = 0; a < m; ++a) {
    int i = where[idx[a]];
    double x[D];
    pos_at(i, tau_sample_, x);
    for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = x[k] + box_ * (double)ev[i].image[k];
  }
}

template <int D>
inline void System<D>::velocities_of(const int* idx, int m, double* out) const {
  for (int a = 0; a < m; ++a)
    for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = clock_.lambda() * hot[where[idx[a]]].v[k];
}

template <int D>
inline void System<D>::positions(bool at_sample, double* out) const {
  const double t = at_sample ? tau_sample_ : tau_now_;
  for (int i = 0; i < n_; ++i) {
    double x[D];
    pos_at(i, t, x);
    for (int k = 0; k < D; ++k) {
      double y = x[k];
      if (y >= box_) y -= box_;
      if (y < 0) y += box_;
      out[(size_t)ident[i] * D + k] = y;
    }
  }
}

template <int D>
inline void System<D>::all_velocities(double* out) const {
  for (int i = 0; i < n_; ++i)
    for (int k = 0; k < D; ++k) out[(size_t)ident[i] * D + k] = clock_.lambda() * hot[i].v[k];
}

template <int D>
inline void System<D>::monitors(double& transverse, double& sk) const {
  const double t = tau_sample_;
  const double turns = 1.0 / box_;  // k x_a = 2 pi x_a/L
  const UnitCircle& circle = UnitCircle::get();
  // For each axis a: J_b = sum m v_b e^{i k x_a}, rho = sum e^{i k x_a}.
  double jr[D][D] = {}, ji[D][D] = {}, rr[D] = {}, ri[D] = {};
  double norm = 0;
  for (int i = 0; i < n_; ++i) {
    double x[D];
    pos_at(i, t, x);
    double m = mass_[hot[i].counter & 1u];
    double v2 = 0;
    for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
    norm += m * m * v2;
    for (int a = 0; a < D; ++a) {
      double sn, cs;
      circle.sincos_turns(x[a] * turns, sn, cs);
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
  sk = s / (D * (double)n_);
}

// Checkpoint layout (unchanged since the format's first version, magic 0x45444d4431 + D):
// magic, N, L, cells per side, the Hot records, the Event records, the cell heads, ident,
// 13 doubles, 7 integers, the watchdog's s, the counters.
template <int D>
inline std::string System<D>::state() const {
  std::string out;
  auto put = [&](const void* p, size_t nbytes) { out.append((const char*)p, nbytes); };
  const int nc = grid_.per_side();
  uint64_t magic = 0x45444d4431ULL + (uint64_t)D, n = (uint64_t)n_;
  put(&magic, 8);
  put(&n, 8);
  put(&box_, 8);
  put(&nc, sizeof(nc));
  static_assert(sizeof(Hot) == 8 * (2 * D + 1) + 8, "Hot is written raw: it must have no padding");
  put(hot.data(), sizeof(Hot) * hot.size());
  // Field by field in the struct's own layout, padding (2D: 8 bytes) written as zeros: the
  // padding of the live records is indeterminate and would make equal states differ.
  static_assert(offsetof(Event, image) + sizeof(Event::image) == 40 + 8 * D,
                "a new Event field must be added to state() and set_state()");
  out.reserve(out.size() + sizeof(Event) * ev.size());
  for (const Event& e : ev) {
    char rec[sizeof(Event)] = {};
    auto field = [&](size_t offset, const void* p, size_t nbytes) {
      std::memcpy(rec + offset, p, nbytes);
    };
    field(offsetof(Event, t_collision), &e.t_collision, sizeof e.t_collision);
    field(offsetof(Event, t_crossing), &e.t_crossing, sizeof e.t_crossing);
    field(offsetof(Event, t_last_collision), &e.t_last_collision, sizeof e.t_last_collision);
    field(offsetof(Event, partner), &e.partner, sizeof e.partner);
    field(offsetof(Event, partner_counter), &e.partner_counter, sizeof e.partner_counter);
    field(offsetof(Event, crossing_dir), &e.crossing_dir, sizeof e.crossing_dir);
    field(offsetof(Event, cell_prev), &e.cell_prev, sizeof e.cell_prev);
    field(offsetof(Event, cell), e.cell, sizeof e.cell);
    field(offsetof(Event, image), e.image, sizeof e.image);
    put(rec, sizeof rec);
  }
  put(grid_.heads(), 4 * (size_t)grid_.count());
  put(ident.data(), 4 * ident.size());
  double sc[13];
  sc[0] = tau_now_;
  clock_.save(sc + 1);  // lambda, anchors, s anchor, its tau, rate
  sc[7] = fluid_energy_;
  sc[8] = rescale_T_;
  sc[9] = tau_sample_;
  sc[10] = tc_model_.time();
  sc[11] = virial_;
  sc[12] = accum_log_;
  put(sc, sizeof(sc));
  long long ic[] = {rescale_every_, (long long)last_rescale_collisions_,
                    (long long)last_renormalise_collisions_,
                    (long long)watchdog_.collisions_at_check(),
                    (long long)watchdog_.events_at_check(), force_elastic_ ? 1LL : 0LL,
                    (long long)sort_every_};
  put(ic, sizeof(ic));
  double wds = watchdog_.s_at_check();
  put(&wds, 8);
  static_assert(std::has_unique_object_representations_v<Counters>, "Counters: no padding");
  put(&counters_, sizeof(counters_));
  return out;
}

template <int D>
inline void System<D>::set_state(const std::string& in) {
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
  if (magic != 0x45444d4431ULL + (uint64_t)D || n != (uint64_t)n_ || Lr != box_ ||
      ncr != grid_.per_side())
    throw std::invalid_argument("checkpoint state does not match this system "
                                "(dimension, particle number, box or cells differ)");
  get(hot.data(), sizeof(Hot) * hot.size());
  get(ev.data(), sizeof(Event) * ev.size());
  get(grid_.heads(), 4 * (size_t)grid_.count());
  get(ident.data(), 4 * ident.size());
  for (int i = 0; i < n_; ++i) {
    if (ident[i] < 0 || ident[i] >= n_) throw std::invalid_argument("checkpoint state is corrupt");
    where[ident[i]] = i;
  }
  double sc[13];
  get(sc, sizeof(sc));
  tau_now_ = sc[0];
  clock_.load(sc + 1);
  fluid_energy_ = sc[7];
  rescale_T_ = sc[8];
  tau_sample_ = sc[9];
  tc_model_.set_time(sc[10]);
  virial_ = sc[11];
  accum_log_ = sc[12];
  long long ic[7];
  get(ic, sizeof(ic));
  rescale_every_ = ic[0];
  last_rescale_collisions_ = (uint64_t)ic[1];
  last_renormalise_collisions_ = (uint64_t)ic[2];
  const uint64_t wd_collisions = (uint64_t)ic[3], wd_events = (uint64_t)ic[4];
  force_elastic_ = ic[5] != 0;
  sort_every_ = (int)ic[6];
  double wd_s;
  get(&wd_s, 8);
  watchdog_.restore(wd_events, wd_collisions, wd_s);
  get(&counters_, sizeof(counters_));
  if (off != in.size()) throw std::invalid_argument("checkpoint state has trailing bytes");
  // The queue is rebuilt from the saved keys; its pop order depends only on them.
  build_queue(false);
}

template <int D>
inline size_t System<D>::bytes() const {
  return hot.capacity() * sizeof(Hot) + ev.capacity() * sizeof(Event) + grid_.bytes() +
         ident.capacity() * 4 + where.capacity() * 4 + queue_.bytes();
}

}  // namespace edmd
