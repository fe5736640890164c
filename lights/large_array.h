// Storage for the large tables and texels of the lights (environment maps and their sampling
// tables, tens to hundreds of megabytes): allocate_large, LargeAllocator (for std::vector) and
// LargeArray (fixed size, uninitialised). Blocks are 64-byte aligned (a cache line) and, from
// 2 MiB on, 2 MiB-aligned and advised to the kernel as transparent huge pages (madvise
// MADV_HUGEPAGE). On this project's VMs a first touch of a 4 KiB page costs ~15 us (64 MiB: 0.9 s
// of page faults) against ~0.2 ms per 2 MiB page, and random reads into a 100 MiB table miss the
// TLB on almost every access with small pages. Thread-safety: like a plain array.
#pragma once

#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

namespace tress {

/// Allocates n * size bytes, cache-line aligned, 2 MiB-aligned and advised as huge pages from
/// 2 MiB on; release with std::free.
inline void* allocate_large(size_t bytes_needed) {
    constexpr size_t k_huge = size_t{2} << 20, k_line = 64;
    // Small blocks stay cache-line aligned: a huge page would commit 2 MiB on first touch.
    const size_t align = bytes_needed >= k_huge ? k_huge : k_line;
    const size_t bytes = (std::max<size_t>(bytes_needed, 1) + align - 1) / align * align;
    void* p = std::aligned_alloc(align, bytes);
    if (!p) throw std::bad_alloc();
    if (align == k_huge) madvise(p, bytes, MADV_HUGEPAGE);  // advice: may be ignored
    return p;
}

/// A std::allocator replacement with the policy of allocate_large (for std::vector storage of
/// large images).
template <typename T>
struct LargeAllocator {
    using value_type = T;
    LargeAllocator() = default;
    template <typename U>
    LargeAllocator(const LargeAllocator<U>&) {}
    T* allocate(size_t n) { return static_cast<T*>(allocate_large(n * sizeof(T))); }
    void deallocate(T* p, size_t) { std::free(p); }
    template <typename U>
    bool operator==(const LargeAllocator<U>&) const { return true; }
};

template <typename T>
class LargeArray {
    static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);

public:
    LargeArray() = default;
    /// n uninitialised elements (n = 0: empty).
    explicit LargeArray(size_t n) : m_size(n) {
        if (n > 0) m_data = static_cast<T*>(allocate_large(n * sizeof(T)));
    }
    LargeArray(LargeArray&& o) noexcept
        : m_data(std::exchange(o.m_data, nullptr)), m_size(std::exchange(o.m_size, 0)) {}
    LargeArray& operator=(LargeArray&& o) noexcept {
        if (this != &o) {
            std::free(m_data);
            m_data = std::exchange(o.m_data, nullptr);
            m_size = std::exchange(o.m_size, 0);
        }
        return *this;
    }
    LargeArray(const LargeArray&) = delete;
    LargeArray& operator=(const LargeArray&) = delete;
    ~LargeArray() { std::free(m_data); }

    size_t size() const { return m_size; }
    bool empty() const { return m_size == 0; }
    T* data() { return m_data; }
    const T* data() const { return m_data; }
    T& operator[](size_t i) { return m_data[i]; }
    const T& operator[](size_t i) const { return m_data[i]; }

private:
    T* m_data = nullptr;
    size_t m_size = 0;
};

}  // namespace tress
