// Counts every heap allocation of a program, for the "does not allocate"
// tests and the benchmarks' allocs/step counter: it replaces the global
// operator new and delete, so include it in exactly ONE source file of a
// program (each test executable here is one file).
//
//   const long before = g_allocations.load();
//   ... code that must not allocate ...
//   EXPECT_EQ(g_allocations.load(), before);
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
