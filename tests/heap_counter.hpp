// Counts every call to malloc, calloc and realloc of a program, for the
// "does not allocate" tests and the benchmarks' allocs/step counter. It
// sees Eigen's allocations (Eigen allocates with std::malloc, which a
// replaced operator new would not see) and those of operator new, which
// allocates through malloc. The wrappers forward to glibc's own
// allocator, so free() accepts their blocks. Include this header in exactly
// ONE source file of a program (each test executable here is one file).
//
// Under AddressSanitizer, which replaces the allocator itself, the wrappers
// are left out and kHeapCounting is false: the tests that need the count skip.
//
//   if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
//   const long before = g_heap.load();
//   ... code that must not allocate ...
//   EXPECT_EQ(g_heap.load(), before);
#pragma once

#include <atomic>
#include <cstddef>

#if defined(__SANITIZE_ADDRESS__)
#define NGRC_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define NGRC_TEST_ASAN 1
#endif
#endif

namespace {
std::atomic<long> g_heap{0};
#ifdef NGRC_TEST_ASAN
constexpr bool kHeapCounting = false;
#else
constexpr bool kHeapCounting = true;
#endif
constexpr const char* kHeapCountingOff =
    "AddressSanitizer replaces malloc: heap calls are counted in the release build";
}  // namespace

#ifndef NGRC_TEST_ASAN
extern "C" {
void* __libc_malloc(std::size_t);               // NOLINT(bugprone-reserved-identifier)
void* __libc_calloc(std::size_t, std::size_t);  // NOLINT(bugprone-reserved-identifier)
void* __libc_realloc(void*, std::size_t);       // NOLINT(bugprone-reserved-identifier)
void* malloc(std::size_t n) {                   // NOLINT(cert-dcl58-cpp)
  g_heap.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {  // NOLINT(cert-dcl58-cpp)
  g_heap.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {  // NOLINT(cert-dcl58-cpp)
  g_heap.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
}
#endif
