// A std::allocator replacement that aligns every allocation to a cache line (64 bytes),
// so that vector loads of 64-byte-aligned offsets (the AVX-512 kernels' channel vectors)
// never straddle two cache lines. AlignedVector<T> is a std::vector with it.
#ifndef DEEPIG_COMMON_ALIGNED_H_
#define DEEPIG_COMMON_ALIGNED_H_

#include <cstddef>
#include <new>
#include <vector>

namespace deepig {

inline constexpr std::size_t kCacheLine = 64;

template <typename T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <typename U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}  // NOLINT(runtime/explicit)

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(kCacheLine)));
  }
  void deallocate(T* p, std::size_t) noexcept {
    ::operator delete(p, std::align_val_t(kCacheLine));
  }

  template <typename U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
  template <typename U>
  bool operator!=(const AlignedAllocator<U>&) const noexcept {
    return false;
  }
};

template <typename T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

}  // namespace deepig

#endif  // DEEPIG_COMMON_ALIGNED_H_
