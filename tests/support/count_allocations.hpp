#pragma once
// A counting global allocator, to prove that a hot path allocates nothing. It replaces the global
// operator new/delete, so include it from exactly one file of a test executable.
// GCC cannot see that the replaced new and delete pair up through malloc/free, hence the pragma.

#include <atomic>
#include <cstdlib>
#include <new>

#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace toolpose::test {
inline std::atomic<long> g_allocations{0};
/// Allocations so far in this process.
inline long allocations() {
  return g_allocations.load();
}
}  // namespace toolpose::test

void* operator new(std::size_t n) {
  ++toolpose::test::g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
