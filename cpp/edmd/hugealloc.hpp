// Allocator for the large per-particle arrays: 64-byte aligned, and on Linux backed by
// transparent huge pages when large (random access over ~100 MB otherwise thrashes the TLB).
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace edmd {

// A load whose value is unused: it holds the core until the line is in (the large-system
// event pipeline issues one before its prefetches, docs/engine-internals.md).
inline void touch(const void* p) { (void)*(const volatile char*)p; }

template <class T>
struct HugeAlloc {
  using value_type = T;
  HugeAlloc() noexcept = default;
  template <class U>
  HugeAlloc(const HugeAlloc<U>&) noexcept {}
  T* allocate(std::size_t n) {
    const std::size_t huge = std::size_t(2) << 20;
    std::size_t bytes = n * sizeof(T);
    std::size_t align = bytes >= huge ? huge : 64;
    std::size_t size = (bytes + align - 1) / align * align;
    if (size == 0) size = align;
    void* p = std::aligned_alloc(align, size);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (align == huge) madvise(p, size, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <class U>
  bool operator==(const HugeAlloc<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const HugeAlloc<U>&) const noexcept { return false; }
};

template <class T>
using hvector = std::vector<T, HugeAlloc<T>>;

}  // namespace edmd
