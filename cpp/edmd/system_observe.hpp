// System<D>: what can be read off a state (temperatures, positions, velocities,
// homogeneity monitors, the smallest gap) and the checkpoint byte string.
// Included by system.hpp.
#pragma once

namespace edmd {

template <int D>
inline double System<D>::temperature() const {
  double e = 0;
  for (int i = 0; i < P.n_fluid; ++i) {
    double v2 = 0;
    for (int k = 0; k < D; ++k) v2 += hot[i].v[k] * hot[i].v[k];
    e += v2;
  }
  return lambda * lambda * mass[0] * e / (D * (double)P.n_fluid);
}

template <int D>
inline double System<D>::species_temperature(int s) const {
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

template <int D>
inline double System<D>::min_gap_ratio() const {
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

template <int D>
inline void System<D>::unwrapped_positions_at(double t, const int* idx, int m, double* out) const {
  for (int a = 0; a < m; ++a) {
    int i = where[idx[a]];
    double x[D];
    pos_at(i, t, x);
    for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = x[k] + L * (double)ev[i].img[k];
  }
}

template <int D>
inline void System<D>::velocities_of(const int* idx, int m, double* out) const {
  for (int a = 0; a < m; ++a)
    for (int k = 0; k < D; ++k) out[(size_t)a * D + k] = lambda * hot[where[idx[a]]].v[k];
}

template <int D>
inline void System<D>::positions_at(double t, double* out) const {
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

template <int D>
inline void System<D>::all_velocities(double* out) const {
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < D; ++k) out[(size_t)ident[i] * D + k] = lambda * hot[i].v[k];
}

template <int D>
inline void System<D>::monitors_at(double t, double& transverse, double& sk) const {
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

template <int D>
inline std::string System<D>::state() const {
  std::string out;
  auto put = [&](const void* p, size_t nbytes) { out.append((const char*)p, nbytes); };
  uint64_t magic = 0x45444d4431ULL + (uint64_t)D, n = (uint64_t)N;
  put(&magic, 8);
  put(&n, 8);
  put(&L, 8);
  put(&nc, sizeof(nc));
  static_assert(sizeof(Hot) == 8 * (2 * D + 1) + 8, "Hot is written raw: it must have no padding");
  put(hot.data(), sizeof(Hot) * hot.size());
  // Field by field in the struct's own layout, padding (2D: 8 bytes) written as zeros: the
  // padding of the live records is indeterminate and would make equal states differ.
  static_assert(offsetof(Event, img) + sizeof(Event::img) == 40 + 8 * D,
                "a new Event field must be added to state() and set_state()");
  out.reserve(out.size() + sizeof(Event) * ev.size());
  for (const Event& e : ev) {
    char rec[sizeof(Event)] = {};
    auto field = [&](size_t offset, const void* p, size_t nbytes) {
      std::memcpy(rec + offset, p, nbytes);
    };
    field(offsetof(Event, tcol), &e.tcol, sizeof e.tcol);
    field(offsetof(Event, tcross), &e.tcross, sizeof e.tcross);
    field(offsetof(Event, tlc), &e.tlc, sizeof e.tlc);
    field(offsetof(Event, partner), &e.partner, sizeof e.partner);
    field(offsetof(Event, pcoll), &e.pcoll, sizeof e.pcoll);
    field(offsetof(Event, cdir), &e.cdir, sizeof e.cdir);
    field(offsetof(Event, cprev), &e.cprev, sizeof e.cprev);
    field(offsetof(Event, cc), e.cc, sizeof e.cc);
    field(offsetof(Event, img), e.img, sizeof e.img);
    put(rec, sizeof rec);
  }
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
  static_assert(std::has_unique_object_representations_v<Counters>, "Counters: no padding");
  put(&cnt, sizeof(cnt));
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

template <int D>
inline size_t System<D>::bytes() const {
  return hot.capacity() * sizeof(Hot) + ev.capacity() * sizeof(Event) +
         head.capacity() * 4 +
         ident.capacity() * 4 + where.capacity() * 4 + queue.bytes();
}

}  // namespace edmd
