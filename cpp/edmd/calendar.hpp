// Paul calendar queue (G. Paul, J. Comput. Phys. 221, 615 (2007)) holding exactly one
// event per particle. Buckets of width dt are unsorted intrusive doubly linked lists; the
// current bucket is a small array sorted by (time, particle index), a total order: the pop
// sequence depends only on the keys, never on the queue's history (nor on dt), so a queue
// rebuilt from saved keys (checkpoint) pops in exactly the same order.
//
// Why a sorted array and not a heap: the bucket holds ~8 events; a pop from the array's end
// is O(1) without a branch, while a heap's sift-down exits at a data-dependent level and
// mispredicts there (measured effect: docs/engine-internals.md).
// An insertion is O(size), so a bucket that grows beyond kMaxSorted events (many events
// at one time, e.g. a lattice with site planes on cell walls: a large share of all particles
// cross at t = 0) turns into a binary min-heap until it is empty: the ascending order of the
// array, reversed, already is a heap.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "hugealloc.hpp"

namespace edmd {

class Calendar {
 public:
  static constexpr int kNow = -1;  // in the current bucket's sorted array
  static constexpr int kNone = -3;

  void init(int n, int nbuckets_log2, double dt, double t_origin) {
    n_ = n;
    nb_ = 1 << nbuckets_log2;
    mask_ = nb_ - 1;
    dt_ = dt;
    inv_dt_ = 1.0 / dt;
    origin_ = t_origin;
    cur_ = 0;
    head_.assign(nb_ + 1, -1);  // last list: overflow
    node_.assign(n, Node{std::numeric_limits<double>::infinity(), -1, -1, kNone, 0});
    now_.assign(n + 1, 0);
    nnow_ = 0;
    heap_mode_ = false;
    // Worth it only when the queue's nodes do not stay in cache.
    lookahead_on_ = n >= kLookaheadMin;
    la_ = -1;
    la_started_ = false;
    n_inf_ = 0;
    n_in_ = 0;
  }

  double key(int i) const { return node_[i].key; }
  // Per-particle arrays to prefetch when a bucket becomes current.
  void set_prefetch(int a, const void* base, size_t stride) {
    pf_base_[a] = (const char*)base;
    pf_stride_[a] = stride;
    if (a + 1 > n_pf_) n_pf_ = a + 1;
  }
  std::size_t bytes() const {
    return head_.capacity() * 4 + node_.capacity() * sizeof(Node) + now_.capacity() * 4;
  }

  // Bucket index relative to the current one; huge (>= nb) for far or infinite times.
  inline long long rel_bucket(double t) const {
    double x = (t - origin_) * inv_dt_;
    if (!(x < 4.0e18)) return std::numeric_limits<long long>::max() / 2;
    long long b = (long long)std::floor(x);
    return b - cur_;
  }

  inline void insert(int i, double t) {
    node_[i].key = t;
    ++n_in_;
    if (std::isinf(t)) ++n_inf_;
    long long rb = rel_bucket(t);
    if (rb <= 0) {
      now_insert(i);
    } else if (rb < nb_) {
      list_push(i, (int)((cur_ + rb) & mask_));
    } else {
      list_push(i, nb_);
    }
  }

  inline void remove(int i) {
    int l = node_[i].loc;
    if (l == kNone) return;
    --n_in_;
    if (std::isinf(node_[i].key)) --n_inf_;
    if (l == kNow) {
      now_remove(i);
    } else {
      list_remove(i, l);
    }
  }

  inline void update(int i, double t) {
    remove(i);
    insert(i, t);
  }

  // Particle with the earliest event, or -1 if every key is infinite.
  inline int top() {
    if (nnow_ > 0) return now_top();
    if (n_in_ == n_inf_) return -1;
    while (nnow_ == 0) advance();
    return now_top();
  }

  inline void pop_top() {
    if (__builtin_expect(heap_mode_, 0)) {
      heap_pop();
    } else {
      const int i = now_[--nnow_];  // the earliest is the last: nothing to move
      node_[i].loc = kNone;
      --n_in_;
    }
    if (__builtin_expect(lookahead_on_, 0)) lookahead();
  }
  // Current top without advancing buckets (-1 if the current bucket is empty).
  inline int peek() const { return nnow_ > 0 ? now_top() : -1; }
  // Current buckets that grew into a heap so far (diagnostics; see the file comment).
  uint64_t heap_buckets() const { return heap_buckets_; }

 private:
  inline bool less(int a, int b) const {
    double ka = node_[a].key, kb = node_[b].key;
    return (ka < kb) | ((ka == kb) & (a < b));  // one branch, not two
  }

  // Software pipeline over the next bucket's list: one node per pop, so that its nodes and
  // particle records are in cache when it becomes current (its list is a pointer chase).
  // Only prefetches: a stale cursor (node moved meanwhile) just prefetches something else.
  __attribute__((noinline)) void lookahead() {
    if (la_ >= 0) {
      la_ = node_[la_].nxt;
    } else if (!la_started_) {
      la_ = head_[(int)((cur_ + 1) & mask_)];
      la_started_ = true;
    }
    if (la_ >= 0) {
      __builtin_prefetch(&node_[la_]);
      for (int a = 0; a < n_pf_; ++a) __builtin_prefetch(pf_base_[a] + (size_t)la_ * pf_stride_[a]);
    }
  }

  void advance() {
    heap_mode_ = false;  // the previous bucket is empty
    la_ = -1;
    la_started_ = false;
    ++cur_;
    int slot = (int)(cur_ & mask_);
    if (slot == 0) {
      // New year: pull overflow entries that now fit.
      int i = head_[nb_];
      while (i >= 0) {
        int nx = node_[i].nxt;
        long long rb = rel_bucket(node_[i].key);
        if (rb < nb_) {
          list_remove(i, nb_);
          if (rb <= 0)
            now_insert(i);
          else
            list_push(i, (int)((cur_ + rb) & mask_));
        }
        i = nx;
      }
    }
    int i = head_[slot];
    head_[slot] = -1;
    while (i >= 0) {
      int nx = node_[i].nxt;
      now_insert(i);
      // These events come next: request their particles' records now (software pipeline).
      for (int a = 0; a < n_pf_; ++a) __builtin_prefetch(pf_base_[a] + (size_t)i * pf_stride_[a]);
      i = nx;
    }
  }

  inline void list_push(int i, int l) {
    int h = head_[l];
    node_[i].nxt = h;
    node_[i].prv = -1;
    if (h >= 0) node_[h].prv = i;
    head_[l] = i;
    node_[i].loc = l;
  }
  inline void list_remove(int i, int l) {
    int p = node_[i].prv, nx = node_[i].nxt;
    if (p >= 0)
      node_[p].nxt = nx;
    else
      head_[l] = nx;
    if (nx >= 0) node_[nx].prv = p;
    node_[i].loc = kNone;
  }

  // The current bucket: now_[0..nnow_) sorted by (key, index), descending, so the earliest
  // event is the last one; or, in heap mode, a binary min-heap (earliest at the root). A
  // particle's position is kept in prv while it is there.
  inline int now_top() const { return heap_mode_ ? now_[0] : now_[nnow_ - 1]; }
  inline void now_insert(int i) {
    node_[i].loc = kNow;
    if (__builtin_expect(heap_mode_, 0)) {
      heap_push(i);
      return;
    }
    int pos = nnow_++;
    while (pos > 0 && less(now_[pos - 1], i)) {
      const int p = now_[pos - 1];
      now_[pos] = p;
      node_[p].prv = pos;
      --pos;
    }
    now_[pos] = i;
    node_[i].prv = pos;
    if (__builtin_expect(nnow_ > kMaxSorted, 0)) to_heap();
  }
  inline void now_remove(int i) {
    int pos = node_[i].prv;
    node_[i].loc = kNone;
    if (__builtin_expect(heap_mode_, 0)) {
      heap_remove(i, pos);
      return;
    }
    --nnow_;
    for (; pos < nnow_; ++pos) {
      const int p = now_[pos + 1];
      now_[pos] = p;
      node_[p].prv = pos;
    }
  }
  // The heap mode is cold: out of line, so that the sorted path stays compact.
  __attribute__((noinline, cold)) void heap_push(int i) { sift_up(i, nnow_++); }
  __attribute__((noinline, cold)) void heap_pop() { remove(now_[0]); }
  __attribute__((noinline, cold)) void to_heap() {
    std::reverse(now_.begin(), now_.begin() + nnow_);  // ascending: a valid min-heap
    for (int k = 0; k < nnow_; ++k) node_[now_[k]].prv = k;
    heap_mode_ = true;
    ++heap_buckets_;
  }
  inline void sift_up(int i, int pos) {
    while (pos > 0) {
      const int parent = (pos - 1) >> 1;
      const int p = now_[parent];
      if (!less(i, p)) break;
      now_[pos] = p;
      node_[p].prv = pos;
      pos = parent;
    }
    now_[pos] = i;
    node_[i].prv = pos;
  }
  inline void sift_down(int i, int pos) {
    for (;;) {
      int c = 2 * pos + 1;
      if (c >= nnow_) break;
      c += (c + 1 < nnow_) & less(now_[c + 1], now_[c]);
      const int cc = now_[c];
      if (!less(cc, i)) break;
      now_[pos] = cc;
      node_[cc].prv = pos;
      pos = c;
    }
    now_[pos] = i;
    node_[i].prv = pos;
  }
  __attribute__((noinline, cold)) void heap_remove(int i, int pos) {
    const int last = now_[--nnow_];
    if (last != i) {
      if (pos > 0 && less(last, now_[(pos - 1) >> 1]))
        sift_up(last, pos);
      else
        sift_down(last, pos);
    }
    if (nnow_ == 0) heap_mode_ = false;
  }

  int n_ = 0, nb_ = 1, mask_ = 0;
  double dt_ = 1.0, inv_dt_ = 1.0, origin_ = 0.0;
  long long cur_ = 0;
  // One record per particle: key, list links (prv = position in now_ while there), place.
  struct Node {
    double key;
    int32_t nxt, prv, loc, pad;
  };
  hvector<Node> node_;
  const char* pf_base_[4] = {};
  size_t pf_stride_[4] = {};
  int n_pf_ = 0;
  hvector<int> head_, now_;
  int nnow_ = 0;
  static constexpr int kMaxSorted = 64;
  bool heap_mode_ = false;
  uint64_t heap_buckets_ = 0;
  static constexpr int kLookaheadMin = 65536;
  bool lookahead_on_ = false;
  int la_ = -1;
  bool la_started_ = false;
  long long n_inf_ = 0, n_in_ = 0;
};

}  // namespace edmd
