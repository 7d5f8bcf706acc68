// Memory probe: the machine limits that bound the event-driven engine beyond the cache.
//
// Prints, for one random 64-byte line per access over a 256 MB array (huge pages on/off):
//   latency    ns per access of a dependent chain (each address depends on the last load);
//   throughput ns per access of independent accesses (as many in flight as the core allows);
//   prefetch   ns per iteration of ~60 ns of dependent arithmetic plus one random load,
//              without and with a software prefetch 4 iterations ahead (does a prefetch to a
//              page whose translation is not in the TLB still work?).
// Standalone on purpose (no granlmp code):
//   g++ -O2 -march=native benchmarks/memory_probe.cpp -o /tmp/memory_probe && /tmp/memory_probe
#include <sys/mman.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

struct Line {
  long v;
  char pad[56];
};

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int main() {
  const size_t bytes = size_t(256) << 20, n = bytes / sizeof(Line);
  const long its = 4000000;
  std::mt19937_64 rng(1);
  std::vector<unsigned> idx(its + 8);
  for (auto& x : idx) x = unsigned(rng() % n);
  std::printf("| pages | latency ns | throughput ns | work only ns | work + load ns | "
              "work + load + prefetch ns |\n|---|---|---|---|---|---|\n");
  for (int huge = 1; huge >= 0; --huge) {
    Line* a = static_cast<Line*>(std::aligned_alloc(size_t(2) << 20, bytes));
    if (huge) madvise(a, bytes, MADV_HUGEPAGE);
    // A random cyclic permutation for the dependent chain.
    std::vector<unsigned> perm(n);
    for (size_t i = 0; i < n; ++i) perm[i] = unsigned(i);
    for (size_t i = n - 1; i > 0; --i) std::swap(perm[i], perm[rng() % i]);
    for (size_t i = 0; i < n; ++i) a[perm[i]].v = perm[(i + 1) % n];
    long p = perm[0], s = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < its / 4; ++k) p = a[p].v;
    const double lat = seconds_since(t0) / (its / 4) * 1e9;
    s += p;
    t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < its; ++k) s += a[idx[k]].v;
    const double thr = seconds_since(t0) / its * 1e9;
    double res[3];
    for (int mode = 0; mode < 3; ++mode) {  // work only, + load, + load and prefetch
      double w = 1.0;
      t0 = std::chrono::steady_clock::now();
      for (long k = 0; k < its; ++k) {
        if (mode == 2) __builtin_prefetch(&a[idx[k + 4]]);
        if (mode >= 1) s += a[idx[k]].v;
        for (int q = 0; q < 30; ++q) {  // a dependent chain the load must hide behind
          w = w * 1.0000001 + 0.5;
          asm volatile("" : "+x"(w));
        }
      }
      res[mode] = seconds_since(t0) / its * 1e9;
      s += long(w) & 1;
    }
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f | %.1f |\n", huge ? "2 MB" : "4 kB", lat,
                thr, res[0], res[1], res[2]);
    std::free(a);
    if (s == 42) std::printf(" ");  // keep the loads
  }
  return 0;
}
