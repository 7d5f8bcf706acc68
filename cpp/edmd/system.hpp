// Event-driven MD of smooth inelastic hard spheres (D = 3) / disks (D = 2): System<D>, the
// particle storage and the event loop. The concepts it is built from live in their own
// headers: CellGrid (cell_grid.hpp), CollisionClock (collision_clock.hpp, the s clock and
// the time anchors), the collision rule of Eq. (2.1) (collision_rule.hpp), the TC model
// (tc_model.hpp), the collapse watchdog (watchdog.hpp) and the event queue (calendar.hpp).
// docs/engine-internals.md describes the design and the measured effect of each choice.
//
// Algorithm:
//  * one scheduled event per particle (its best collision or its next cell crossing),
//    validated lazily by the partner's collision counter;
//  * O(1) Paul calendar queue, pop order a total order on (time, slot);
//  * cell list (width >= largest contact distance, wider when dilute) with cell-crossing
//    events; on a crossing only the newly exposed slab of cells is scanned while the
//    stored best collision is still valid; particle storage re-sorted by cell at every
//    renormalisation for cache locality (ident/where map slots to particle ids);
//  * lazy per-particle clocks: (x, v, t) per particle, free-streamed only when it takes
//    part in an event; the hot record (x, v, t, counter, cell link) is one 64-byte line in
//    3D, everything else touched per event is a second line (Event);
//  * scans gather the non-empty neighbour cells first and prefetch, then test all pairs
//    branch-free into a short kept list, then take the cancellation-free root
//    t = c / (-b + sqrt(b^2 - ac)) of the kept pairs only;
//  * software pipeline: while an event is processed, the next one's partner and the cell
//    heads it will read are requested (deeper for systems beyond the last-level cache);
//  * rescaled HCS mode: a global velocity rescale is O(1) through the clock's lambda, event
//    queue untouched; lambda is folded into the particles at each O(N) renormalisation
//    (which also moves the time origin, removes round-off momentum and re-sums the energy).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "calendar.hpp"
#include "cell_grid.hpp"
#include "collision_clock.hpp"
#include "collision_rule.hpp"
#include "hugealloc.hpp"
#include "tc_model.hpp"
#include "unit_circle.hpp"
#include "watchdog.hpp"

namespace edmd {

struct Counters {
  uint64_t events = 0;
  uint64_t collisions = 0;
  uint64_t cell_crossings = 0;
  uint64_t invalid_events = 0;
  uint64_t tc_elastic = 0;
  uint64_t receding_skip = 0;   // popped collision no longer approaching (round-off)
  uint64_t rescales = 0;
  uint64_t renormalisations = 0;
  uint64_t full_scans = 0;
  uint64_t sorts = 0;
  uint64_t slab_scans = 0;
};

struct Params {
  double box_length = 0;
  int n_fluid = 0;            // particles [0, n_fluid) are fluid, the rest impurities
  double mass[2] = {1, 1};
  double diam[2] = {1, 1};
  double alpha[2][2] = {{1, 1}, {1, 1}};
  double tc = 0;              // TC-model time (physical)
  double number_density = 0;  // fluid n, for the s clock (l = 1/n)
  double cell_factor = 1.0;   // cell width >= cell_factor * largest contact distance
  double crossing_cost = 0;   // crossing / pair-test cost, dilute_cell_width (0: no widening)
  double collapse_ratio = 1000.0;  // collisions per particle per unit s that means collapse
};

template <int D>
class System {
 public:
  struct alignas(D == 3 ? 64 : 16) Hot {  // 3D: exactly one cache line; 2D: 48 bytes
    double x[D];
    double v[D];
    double t;            // time of x
    uint32_t counter;    // 2 * collision count + species (lowest bit)
    int32_t cell_next;   // next particle in the same cell
  };
  // Everything else touched per event, in one cache line.
  struct alignas(64) Event {
    double t_collision;       // best predicted collision (absolute time) or +inf
    double t_crossing;        // next cell crossing
    double t_last_collision;  // TC model
    int32_t partner;          // -1: none
    uint32_t partner_counter; // partner's counter when predicted
    int32_t crossing_dir;     // 2 * axis + (1 if upward)
    int32_t cell_prev;        // previous particle in the same cell
    int32_t cell[D];          // cell coordinates
    int32_t image[D];         // periodic images crossed (unwrapped = x + image L)
  };

  static constexpr double kInf = std::numeric_limits<double>::infinity();
  // Particle records beyond the last-level cache: the deeper prefetch pipeline pays off.
  static constexpr size_t kLargeBytes = size_t(16) << 20;

  System(const Params& p, const double* pos, const double* vel, const int* species, int n);

  // ------------------------------------------------------------------ settings
  void set_elastic(bool e) { force_elastic_ = e; }
  void set_rescale(long long every_collisions, double T_target);
  void set_tc(double tc) { tc_model_.set_time(tc); }
  // Re-sort the storage by cell every k renormalisations (0: never).
  void set_sort_every(int k);
  // Mean events per calendar bucket, used from the next queue rebuild.
  void set_bucket_events(double b);
  void set_deep_prefetch(bool on) { deep_prefetch_ = on; }
  bool deep_prefetch() const { return deep_prefetch_; }

  // ------------------------------------------------------------------ queries
  int size() const { return n_; }
  double box_length() const { return box_; }
  int cells_per_side() const { return grid_.per_side(); }
  double cell_width() const { return grid_.width(); }
  double temperature() const;
  double species_temperature(int s) const;
  // Physical time now and at the last sample point (advance_to_s).
  double time() const { return clock_.phys_time(tau_now_); }
  double sample_time() const { return clock_.phys_time(tau_sample_); }
  double s() const { return clock_.s_at(tau_now_); }
  const Counters& counters() const { return counters_; }
  double virial() const { return virial_; }
  double accumulated_log_cooling() const { return accum_log_; }
  // Minimum of r_ij / sigma_ij over all pairs in neighbouring cells (now).
  double min_gap_ratio() const;

  // ------------------------------------------------------------------ advancing
  // Run until n more collisions happened (or max_events events). Returns collisions done.
  long long advance_collisions(long long ncoll, long long max_events);
  // Run until the s clock reaches s_target (stopping before the event that would pass it)
  // or max_events events were processed. Returns true when s_target was reached; then
  // sample_time() is the time at which s == s_target.
  bool advance_to_s(double s_target, long long max_events);

  // ------------------------------------------------------------------ sampling
  // Unwrapped positions (at the sample time) and velocities of the particles idx[0..m).
  void tracer_positions(const int* idx, int m, double* out) const;
  void velocities_of(const int* idx, int m, double* out) const;
  // Wrapped positions of all particles (into [0, L)), now or at the sample time.
  void positions(bool at_sample, double* out) const;
  void all_velocities(double* out) const;
  // Homogeneity monitors at the sample time: transverse-velocity ratio and S(k_min).
  void monitors(double& transverse, double& sk) const;

  // ------------------------------------------------------------------ rescaling
  // Multiply all velocities by f: O(1) through the clock's lambda, queue untouched.
  void scale_velocities(double f);
  // Rescale so the fluid temperature becomes T (exact O(N) sum); returns ln(T_before / T).
  double rescale_temperature(double T);
  // Fold lambda into the velocities and move the time origin to now; O(N), then the queue
  // is re-bucketed.
  void renormalise();

  // ------------------------------------------------------------------ state
  // Everything that determines the future, as one byte string.
  std::string state() const;
  void set_state(const std::string& in);

  size_t bytes() const;
  // Current buckets of the event queue that outgrew the sorted array (see calendar.hpp).
  uint64_t queue_heap_buckets() const { return queue_.heap_buckets(); }

 private:
  // ------------------------------------------------------------------ data
  // from Params, what the loop reads (the rest lives in the grid, clock, TC model, watchdog)
  int n_fluid_;
  double number_density_;
  double alpha_[2][2];
  int n_;
  double box_;
  bool has_impurities_;
  double sigma_[2][2], sigma2_[2][2], mass_[2];
  CellGrid<D> grid_;
  CollisionClock<D> clock_;
  TcModel tc_model_;
  CollapseWatchdog watchdog_;
  Counters counters_;
  double tau_now_ = 0, tau_sample_ = 0;  // internal time tau
  double fluid_energy_ = 0;              // of the stored velocities
  double virial_ = 0;     // sum over collisions of mu (1 + alpha) |g.n| r (physical units)
  double accum_log_ = 0;  // sum of ln(T_before / T_after) over periodic rescales
  bool force_elastic_ = false;
  long long rescale_every_ = 0;
  double rescale_T_ = 1.0;
  uint64_t last_rescale_collisions_ = 0, last_renormalise_collisions_ = 0;
  double bucket_events_ = 8.0;  // mean events per calendar bucket
  int renormalise_every_ = 4;   // renormalise (and re-sort) every this many N collisions
  int sort_every_ = 1;          // sort storage every this many renormalisations (0: never)
  bool deep_prefetch_ = false;

  hvector<Hot> hot;
  // Storage is re-sorted by cell for cache locality: ident[slot] = particle id (input order),
  // where[id] = slot. Everything visible from outside uses ids.
  std::vector<int32_t> ident, where;
  hvector<Event> ev;
  Calendar queue_;

  // The cell lists' links, stored in the particle records (for CellGrid::insert/remove).
  struct CellLinks {
    Hot* hot;
    Event* ev;
    int32_t& next(int i) const { return hot[i].cell_next; }
    int32_t& prev(int i) const { return ev[i].cell_prev; }
  };
  CellLinks links() { return CellLinks{hot.data(), ev.data()}; }

  inline double sigma(int i, int j) const {
    return has_impurities_ ? sigma_[hot[i].counter & 1u][hot[j].counter & 1u] : sigma_[0][0];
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
  inline int cell_of(int i) const { return grid_.index(ev[i].cell); }
  inline void neighbour_tables(int i, int idx[D][3], double sh[D][3]) const {
    grid_.neighbour_tables(ev[i].cell, idx, sh);
  }

  void place_particles(const double* pos, const double* vel, const int* species);
  void recompute_energy();
  // Sum of the stored fluid velocities squared (energy and temperature share it).
  double fluid_v2_sum() const;
  // Sum of the stored velocities squared of species s (0 fluid, 1 impurity); its count.
  double species_v2_sum(int s, int* count) const;
  // Permute the storage so particles of one cell are contiguous and cells are in index
  // order (counting sort, stable in the old slot order: deterministic). O(N).
  void sort_by_cell();
  template <class V>
  static void permute(V& a, const std::vector<int32_t>& order);
  void build_queue(bool predict);

  // Each loop is compiled once per pipeline depth (see step), so the small-system loop is
  // exactly as tight as without the large-system path.
  template <bool Large>
  long long advance_collisions_t(long long ncoll, long long max_events);
  template <bool Large>
  bool advance_to_s_t(double s_target, long long max_events);

  // ------------------------------------------------------------------ prediction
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
  static inline void roots(const Kept& K, int nk, double& bd, int& bj);
  template <bool Multi, bool Shifted>
  inline void scan_cells_t(const Hot& hi, const int* first, const double (*shift)[D],
                           double t, double& best_dt, int& best_j) const;
  // shifted: some of the cells are periodic images (i is in an edge cell); otherwise the
  // shifts are not even written.
  inline void scan_cells(const Hot& hi, const int* first, const double (*shift)[D],
                         bool shifted, double t, double& best_dt, int& best_j) const;

  // Branch-free: the signs of the velocity components are random, so branches on them
  // mispredict about half the time. Ties go to the lowest axis.
  inline void crossing_time(int i);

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
  inline void gather(int i, Gathered& g) const;
  // Append cell c (periodic shift s) to a gather list when it is not empty, and prefetch
  // its first particle. Branch-free (an empty cell prefetches slot 0 and is overwritten by
  // the next): a branch on head < 0 mispredicts about every other cell.
  template <bool Shifted>
  inline void gather_cell(int c, const double* s, int* first, double (*shift)[D],
                          int& m) const;
  template <bool Shifted>
  inline void gather_t(const int idx[D][3], const double sh[D][3], Gathered& g) const;
  // Phase 2: earliest collision with the gathered particles, then schedule.
  // queued: i still holds a queue entry (a collision partner); otherwise it was popped or
  // the queue is new. Known at every call site, so the queue needs no "is it in?" branch.
  template <bool queued = false>
  inline void predict_gathered(int i, double t, const Gathered& g);
  // Full prediction for i, synced at t.
  void predict_full(int i, double t);

  // ------------------------------------------------------------------ events
  // Rows of the 3^D neighbour cells (one prefetch per row of three cells).
  inline void prefetch_heads(int i) const;
  // The cells whose heads particle i's next event reads, given to f (first the one that
  // i is in or enters): for a cell crossing the new cell and the slab beyond it (offset 2
  // along the crossing axis from the old cell, 1 in the others), else the 3^D neighbours.
  template <class F>
  inline void for_each_event_cell(int i, F&& f) const;
  // Request what the event after the current one will touch (software pipeline).
  template <bool Large>
  inline void prefetch_next_event();
  template <bool Large>
  inline void step(int i);

  void do_crossing(int i, double t);
  // Gather the newly exposed slab of cells (offset o along axis k) into first / shift.
  inline int gather_slab(int k, int o, const int idx[D][3], const double sh[D][3],
                         int* first, double (*shift)[D]) const;
  // Contact of the synced pair a, b: unit normal from a to b, distance, gn = unit . (v_b -
  // v_a). False when the pair no longer approaches (round-off).
  inline bool contact(const Hot& a, const Hot& b, double* unit, double& rn, double& gn) const;
  void collide(int i, int j, double t);
  // Periodic temperature rescale and renormalisation after a collision.
  inline void after_collision();
  void check_collapse() {
    if (watchdog_.due(counters_.events, n_))
      watchdog_.check(counters_.events, counters_.collisions, s(), tau_now_, n_);
  }
};

}  // namespace edmd

// Member definitions, by topic.
#include "system_setup.hpp"
#include "system_observe.hpp"
#include "system_scan.hpp"
#include "system_events.hpp"
