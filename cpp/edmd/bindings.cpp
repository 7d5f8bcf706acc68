// pybind11 module granlmp.edmd._core: the low-level event-driven engine.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <initializer_list>
#include <memory>
#include <optional>

#include "system.hpp"

namespace py = pybind11;
using edmd::Params;

namespace {

using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IArr = py::array_t<int, py::array::c_style | py::array::forcecast>;

class PySystem {
 public:
  PySystem(int dim, double L, Arr pos, Arr vel, IArr species, int n_fluid, std::vector<double> mass,
           std::vector<double> diam, std::vector<std::vector<double>> alpha, double tc,
           double number_density, double cell_factor, double collapse_ratio,
           std::optional<double> crossing_cost) {
    if (dim != 2 && dim != 3) throw std::invalid_argument("dim must be 2 or 3");
    if (pos.ndim() != 2 || pos.shape(1) != dim)
      throw std::invalid_argument("pos must have shape (n, dim)");
    if (vel.ndim() != 2 || vel.shape(0) != pos.shape(0) || vel.shape(1) != dim)
      throw std::invalid_argument("vel must have the shape of pos");
    if (species.ndim() != 1 || species.shape(0) != pos.shape(0))
      throw std::invalid_argument("species must have shape (n,)");
    if (mass.size() != 2 || diam.size() != 2 || alpha.size() != 2 || alpha[0].size() != 2 ||
        alpha[1].size() != 2)
      throw std::invalid_argument("mass, diam need 2 entries and alpha must be 2x2");
    if (!(collapse_ratio > 0)) throw std::invalid_argument("collapse_ratio must be > 0");
    Params p;
    p.box_length = L;
    p.n_fluid = n_fluid;
    for (int a = 0; a < 2; ++a) {
      p.mass[a] = mass[a];
      p.diam[a] = diam[a];
      for (int b = 0; b < 2; ++b) p.alpha[a][b] = alpha[a][b];
    }
    if (p.alpha[0][1] != p.alpha[1][0]) throw std::invalid_argument("alpha must be symmetric");
    p.tc = tc;
    p.number_density = number_density;
    p.cell_factor = cell_factor;
    p.crossing_cost = crossing_cost ? *crossing_cost : edmd::default_crossing_cost(dim);
    p.collapse_ratio = collapse_ratio;
    n_ = (int)pos.shape(0);
    if ((long long)pos.shape(0) > 200000000LL) throw std::invalid_argument("too many particles");
    dim_ = dim;
    if (dim == 2)
      s2_ = std::make_unique<edmd::System<2>>(p, pos.data(), vel.data(), species.data(), n_);
    else
      s3_ = std::make_unique<edmd::System<3>>(p, pos.data(), vel.data(), species.data(), n_);
  }

  template <class F>
  auto with(F&& f) {
    if (dim_ == 2) return f(*s2_);
    return f(*s3_);
  }
  template <class F>
  auto with(F&& f) const {
    if (dim_ == 2) return f(*s2_);
    return f(*s3_);
  }

  int dim_ = 3, n_ = 0;
  std::unique_ptr<edmd::System<2>> s2_;
  std::unique_ptr<edmd::System<3>> s3_;
};

IArr check_index(IArr idx, int n) {
  if (idx.ndim() != 1) throw std::invalid_argument("index array must be 1-D");
  auto r = idx.unchecked<1>();
  for (py::ssize_t a = 0; a < r.shape(0); ++a)
    if (r(a) < 0 || r(a) >= n) throw std::invalid_argument("particle index out of range");
  return idx;
}

// Element k of an output buffer: a writeable, C-contiguous float64 array whose trailing
// shape is `tail` (checked; never a converted copy, which would drop what is written).
double* buffer_row(const py::object& buf, py::ssize_t k, std::initializer_list<py::ssize_t> tail,
                   const char* name) {
  if (!py::isinstance<py::array>(buf)) throw std::invalid_argument(std::string(name) + ": not an array");
  auto a = py::reinterpret_borrow<py::array>(buf);
  const bool ok = a.dtype().is(py::dtype::of<double>()) && a.writeable() &&
                  (a.flags() & py::array::c_style) && a.ndim() == (py::ssize_t)tail.size() + 1;
  if (!ok) throw std::invalid_argument(std::string(name) + ": needs a writeable C-contiguous float64 array");
  py::ssize_t stride = 1, axis = 1;
  for (py::ssize_t t : tail) {
    if (a.shape(axis++) != t) throw std::invalid_argument(std::string(name) + ": wrong shape");
    stride *= t;
  }
  if (k < 0 || k >= a.shape(0)) throw std::invalid_argument(std::string(name) + ": sample out of range");
  return static_cast<double*>(a.mutable_data()) + k * stride;
}

// Eq. (2.1) applied to one pair, for testing the rule on its own (see collision_rule.hpp).
template <int D>
py::tuple collision_rule_d(const double* vi0, const double* vj0, const double* n, double mi,
                           double mj, double alpha) {
  double norm2 = 0;
  for (int k = 0; k < D; ++k) norm2 += n[k] * n[k];
  if (!(norm2 > 0) || !std::isfinite(norm2))
    throw std::invalid_argument("normal must be a finite non-zero vector");
  const double nn = std::sqrt(norm2);
  double unit[D], vi[D], vj[D], gn = 0;
  for (int k = 0; k < D; ++k) {
    unit[k] = n[k] / nn;
    vi[k] = vi0[k];
    vj[k] = vj0[k];
    gn += unit[k] * (vj[k] - vi[k]);
  }
  if (!(gn < 0)) throw std::invalid_argument("the pair must approach: normal . (v_j - v_i) < 0");
  const double J = edmd::apply_collision_rule<D>(vi, vj, unit, gn, mi, mj, alpha);
  const double dE = edmd::collision_energy_change(mi, mj, alpha, gn);
  Arr out_i(D), out_j(D);
  for (int k = 0; k < D; ++k) {
    out_i.mutable_data()[k] = vi[k];
    out_j.mutable_data()[k] = vj[k];
  }
  return py::make_tuple(out_i, out_j, J, dE);
}

// Settings: elastic mode, rescaling, TC time, storage sort, queue buckets, prefetch depth.
void bind_settings(py::class_<PySystem>& c) {
  c
      .def("set_elastic", [](PySystem& s, bool e) { s.with([&](auto& x) { x.set_elastic(e); }); },
           py::arg("elastic"), "Force all collisions elastic (alpha = 1), e.g. for melting.")
      .def("set_rescale",
           [](PySystem& s, long long every, double T) {
             s.with([&](auto& x) { x.set_rescale(every, T); });
           },
           py::arg("every_collisions"), py::arg("temperature") = 1.0,
           "Rescale the fluid temperature to `temperature` every `every_collisions` "
           "collisions (0: off). O(1): a global velocity scale.")
      .def("set_sort_every",
           [](PySystem& s, int k) {
             s.with([&](auto& x) { x.set_sort_every(k); });
           },
           py::arg("renormalisations"),
           "Re-sort particle storage by cell every k renormalisations (0: never).")
      .def("set_bucket_events",
           [](PySystem& s, double b) {
             s.with([&](auto& x) { x.set_bucket_events(b); });
           },
           py::arg("events"),
           "Mean events per calendar bucket, used from the next queue rebuild (renormalise). "
           "Changes speed only, never the trajectory.")
      .def("set_deep_prefetch",
           [](PySystem& s, bool on) { s.with([&](auto& x) { x.set_deep_prefetch(on); }); },
           py::arg("on"),
           "Use the deeper prefetch pipeline meant for systems beyond the cache (on by "
           "default above about 1.3e5 particles). Changes speed only, never the trajectory.")
      .def_property_readonly("deep_prefetch",
                             [](const PySystem& s) { return s.with([](auto& x) { return x.deep_prefetch(); }); })
      .def("set_tc", [](PySystem& s, double tc) { s.with([&](auto& x) { x.set_tc(tc); }); });
}

// Advancing the event loop.
void bind_advancing(py::class_<PySystem>& c) {
  c
      .def("advance_collisions",
           [](PySystem& s, long long n, long long max_events) {
             if (max_events <= 0) throw std::invalid_argument("max_events must be > 0");
             py::gil_scoped_release rel;
             return s.with([&](auto& x) { return x.advance_collisions(n, max_events); });
           },
           py::arg("n"), py::arg("max_events") = (long long)1 << 62,
           "Process events until n more collisions happened or max_events events; returns "
           "the number of collisions done.")
      .def("advance_to_s",
           [](PySystem& s, double st, long long max_events) {
             if (!std::isfinite(st)) throw std::invalid_argument("s target must be finite");
             if (max_events <= 0) throw std::invalid_argument("max_events must be > 0");
             py::gil_scoped_release rel;
             return s.with([&](auto& x) { return x.advance_to_s(st, max_events); });
           },
           py::arg("s_target"), py::arg("max_events") = (long long)1 << 62,
           "Process events until the s clock would pass s_target (True; the sample time is "
           "then sample_time) or max_events events were processed (False).");
}

// Clocks, counters and thermodynamic queries.
void bind_queries(py::class_<PySystem>& c) {
  c
      .def_property_readonly("sample_time",
                             [](const PySystem& s) {
                               return s.with([](auto& x) { return x.sample_time(); });
                             })
      .def_property_readonly("time",
                             [](const PySystem& s) {
                               return s.with([](auto& x) { return x.time(); });
                             })
      .def_property_readonly("s", [](const PySystem& s) { return s.with([](auto& x) { return x.s(); }); })
      .def_property_readonly("collisions", [](const PySystem& s) {
        return s.with([](auto& x) { return (unsigned long long)x.counters().collisions; });
      })
      .def_property_readonly("virial", [](const PySystem& s) { return s.with([](auto& x) { return x.virial(); }); })
      .def_property_readonly("accum_log", [](const PySystem& s) {
        return s.with([](auto& x) { return x.accumulated_log_cooling(); });
      })
      .def_property_readonly("box_length", [](const PySystem& s) { return s.with([](auto& x) { return x.box_length(); }); })
      .def_property_readonly("cells_per_side", [](const PySystem& s) { return s.with([](auto& x) { return x.cells_per_side(); }); })
      .def_property_readonly("cell_width", [](const PySystem& s) { return s.with([](auto& x) { return x.cell_width(); }); })
      .def("temperature", [](const PySystem& s) { return s.with([](auto& x) { return x.temperature(); }); },
           "Fluid kinetic temperature (Eq. 2.17), exact O(N) sum.")
      .def("species_temperature",
           [](const PySystem& s, int sp) {
             if (sp != 0 && sp != 1) throw std::invalid_argument("species must be 0 or 1");
             return s.with([&](auto& x) { return x.species_temperature(sp); });
           })
      .def("rescale_temperature",
           [](PySystem& s, double T) { return s.with([&](auto& x) { return x.rescale_temperature(T); }); },
           py::arg("temperature"), "Scale velocities so the fluid T is `temperature`; returns ln(T_old/T).")
      .def("renormalise", [](PySystem& s) { s.with([](auto& x) { x.renormalise(); }); })
      .def("min_gap_ratio", [](const PySystem& s) { return s.with([](auto& x) { return x.min_gap_ratio(); }); },
           "Smallest r_ij/sigma_ij over pairs in neighbouring cells at the current time.")
      .def("counters",
           [](const PySystem& s) {
             return s.with([](auto& x) {
               py::dict d;
               const auto& c = x.counters();
               d["events"] = c.events;
               d["collisions"] = c.collisions;
               d["cell_crossings"] = c.cell_crossings;
               d["invalid_events"] = c.invalid_events;
               d["tc_elastic"] = c.tc_elastic;
               d["receding_skip"] = c.receding_skip;
               d["rescales"] = c.rescales;
               d["renormalisations"] = c.renormalisations;
               d["full_scans"] = c.full_scans;
               d["sorts"] = c.sorts;
               d["slab_scans"] = c.slab_scans;
               d["queue_heap_buckets"] = x.queue_heap_buckets();
               return d;
             });
           });
}

// Positions, velocities and monitors.
void bind_sampling(py::class_<PySystem>& c) {
  c
      .def("positions",
           [](const PySystem& s, bool at_sample) {
             Arr out({(py::ssize_t)s.n_, (py::ssize_t)s.dim_});
             s.with([&](auto& x) { x.positions(at_sample, out.mutable_data()); });
             return out;
           },
           py::arg("at_sample") = false, "Wrapped positions of all particles, shape (n, dim).")
      .def("velocities",
           [](const PySystem& s) {
             Arr out({(py::ssize_t)s.n_, (py::ssize_t)s.dim_});
             s.with([&](auto& x) { x.all_velocities(out.mutable_data()); });
             return out;
           })
      .def("tracer_positions",
           [](const PySystem& s, IArr idx) {
             check_index(idx, s.n_);
             Arr out({(py::ssize_t)idx.shape(0), (py::ssize_t)s.dim_});
             s.with([&](auto& x) {
               x.tracer_positions(idx.data(), (int)idx.shape(0), out.mutable_data());
             });
             return out;
           },
           py::arg("index"), "Unwrapped positions at the sample time, shape (m, dim).")
      .def("tracer_velocities",
           [](const PySystem& s, IArr idx) {
             check_index(idx, s.n_);
             Arr out({(py::ssize_t)idx.shape(0), (py::ssize_t)s.dim_});
             s.with([&](auto& x) { x.velocities_of(idx.data(), (int)idx.shape(0), out.mutable_data()); });
             return out;
           },
           py::arg("index"))
      .def("monitors",
           [](const PySystem& s) {
             double tr = 0, sk = 0;
             s.with([&](auto& x) { x.monitors(tr, sk); });
             py::dict d;
             d["transverse_ratio"] = tr;
             d["structure_factor_kmin"] = sk;
             return d;
           },
           "Homogeneity monitors at the sample time (O(N)).")
      .def("sample_into",
           [](const PySystem& s, py::ssize_t k, IArr idx, const py::object& pos,
              const py::object& vel, const py::object& transverse, const py::object& sk) {
             check_index(idx, s.n_);
             const py::ssize_t m = idx.shape(0), d = s.dim_;
             double* p = pos.is_none() ? nullptr : buffer_row(pos, k, {m, d}, "pos");
             double* v = vel.is_none() ? nullptr : buffer_row(vel, k, {m, d}, "vel");
             double* t = transverse.is_none() ? nullptr : buffer_row(transverse, k, {}, "transverse");
             double* q = sk.is_none() ? nullptr : buffer_row(sk, k, {}, "sk");
             s.with([&](auto& x) {
               if (p != nullptr) x.tracer_positions(idx.data(), (int)m, p);
               if (v != nullptr) x.velocities_of(idx.data(), (int)m, v);
               if (t != nullptr || q != nullptr) {
                 double tr = 0, sf = 0;
                 x.monitors(tr, sf);
                 if (t != nullptr) *t = tr;
                 if (q != nullptr) *q = sf;
               }
             });
           },
           py::arg("k"), py::arg("index"), py::arg("pos"), py::arg("vel"),
           py::arg("transverse"), py::arg("sk"),
           "Sample k written in place (what tracer_positions, tracer_velocities and monitors "
           "return): row k of pos and vel ((M, m, dim)) and element k of transverse and sk "
           "((M,)), each a writeable C-contiguous float64 array or None to skip it.");
}

// Checkpoint state and memory use.
void bind_state(py::class_<PySystem>& c) {
  c
      .def("get_state",
           [](const PySystem& s) { return py::bytes(s.with([](auto& x) { return x.state(); })); },
           "The full dynamic state as bytes (for checkpoints).")
      .def("set_state",
           [](PySystem& s, py::bytes b) {
             std::string st = b;
             s.with([&](auto& x) { x.set_state(st); });
           },
           py::arg("state"))
      .def("memory_bytes", [](const PySystem& s) { return s.with([](auto& x) { return x.bytes(); }); },
           "Bytes held by the particle, event, cell and queue arrays.");
}

// The collision rule alone, for tests.
void bind_collision_rule(py::module_& m) {
  m.def("collision_rule",
        [](Arr v_i, Arr v_j, Arr normal, double m_i, double m_j, double alpha) {
          const py::ssize_t d = v_i.size();
          if ((d != 2 && d != 3) || v_i.ndim() != 1 || v_j.ndim() != 1 || normal.ndim() != 1 ||
              v_j.size() != d || normal.size() != d)
            throw std::invalid_argument("v_i, v_j and normal must be vectors of length 2 or 3");
          if (!(m_i > 0) || !(m_j > 0) || !std::isfinite(m_i) || !std::isfinite(m_j))
            throw std::invalid_argument("masses must be positive and finite");
          if (!(alpha > 0 && alpha <= 1))
            throw std::invalid_argument("alpha must be in (0, 1]");
          if (d == 2)
            return collision_rule_d<2>(v_i.data(), v_j.data(), normal.data(), m_i, m_j, alpha);
          return collision_rule_d<3>(v_i.data(), v_j.data(), normal.data(), m_i, m_j, alpha);
        },
        py::arg("v_i"), py::arg("v_j"), py::arg("normal"), py::arg("m_i"), py::arg("m_j"),
        py::arg("alpha"), R"doc(
The engine's collision rule, Eq. (2.1), for one pair at contact.

`normal` points from i to j (any length); the pair must approach. Returns
(v_i', v_j', J, dE): post-collision velocities, the momentum transfer
J = (1 + alpha) mu (n . (v_j - v_i)) (negative) and the kinetic energy change
-mu (1 - alpha^2) (n . g)^2 / 2 (Sec. 2).
)doc");
}

// The monitors' sin and cos (unit_circle.hpp), for testing the table on its own.
void bind_unit_circle(py::module_& m) {
  m.def("sincos_turns",
        [](Arr u) {
          Arr s(u.request().shape), c(u.request().shape);
          const edmd::UnitCircle& circle = edmd::UnitCircle::get();
          const double* x = u.data();
          double* ps = s.mutable_data();
          double* pc = c.mutable_data();
          for (py::ssize_t k = 0; k < u.size(); ++k) circle.sincos_turns(x[k], ps[k], pc[k]);
          return py::make_tuple(s, c);
        },
        py::arg("u"), "(sin(2 pi u), cos(2 pi u)) from the monitors' unit-circle table.");
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "Event-driven MD of smooth inelastic hard spheres/disks (granlmp.edmd core)";
  py::register_exception<edmd::CollapseError>(m, "CollapseError", PyExc_RuntimeError);

  bind_collision_rule(m);
  bind_unit_circle(m);

  py::class_<PySystem> c(m, "System", R"doc(
Low-level EDMD system: one scheduled event per particle, calendar queue, cell lists.

Particles [0, n_fluid) are fluid (species 0), the rest impurities (species 1).
Velocities are physical; time is the physical time t; the s clock (Eq. 2.22) is
s = int n sqrt(2 T_fluid) dt with n the fluid number density.
Cells are at least cell_factor times the largest contact distance wide; in dilute
fluids wider, at the width that minimises crossings against pair tests for a crossing
costing crossing_cost pair tests (None: the measured default for dim; 0: no widening).
)doc");
  c.def(py::init<int, double, Arr, Arr, IArr, int, std::vector<double>, std::vector<double>,
                    std::vector<std::vector<double>>, double, double, double, double,
                    std::optional<double>>(),
           py::arg("dim"), py::arg("box_length"), py::arg("pos"), py::arg("vel"),
           py::arg("species"), py::arg("n_fluid"), py::arg("mass"), py::arg("diam"),
           py::arg("alpha"), py::arg("tc") = 0.0, py::arg("number_density"),
           py::arg("cell_factor") = 1.0, py::arg("collapse_ratio") = 1000.0,
           py::arg("crossing_cost") = py::none())
      .def_property_readonly("dim", [](const PySystem& s) { return s.dim_; })
      .def_property_readonly("n", [](const PySystem& s) { return s.n_; });
  bind_settings(c);
  bind_advancing(c);
  bind_queries(c);
  bind_sampling(c);
  bind_state(c);
}
