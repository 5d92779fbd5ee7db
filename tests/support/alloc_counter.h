// Counts heap allocations made by the calling thread: malloc and friends are
// replaced (forwarding to glibc's own), so operator new, which uses malloc, is
// counted too. Per thread, because the face verifier's thread allocates by
// design (daemon/frame_processor.h) while the frame loop must not. Include in
// exactly one .cpp of a test executable.
#pragma once

#include <cstddef>
#include <cstdint>

extern "C" {
void *__libc_malloc(std::size_t);
void *__libc_calloc(std::size_t, std::size_t);
void *__libc_realloc(void *, std::size_t);
void *__libc_memalign(std::size_t, std::size_t);
void __libc_free(void *);
}

namespace gazed::test {

inline thread_local bool g_count_allocations = false;
inline thread_local std::uint64_t g_allocations = 0;

// Counts this thread's allocations while alive.
class AllocationScope {
public:
	AllocationScope() : start_(g_allocations) { g_count_allocations = true; }
	~AllocationScope() { g_count_allocations = false; }
	std::uint64_t count() const { return g_allocations - start_; }

private:
	std::uint64_t start_;
};

} // namespace gazed::test

#define GAZED_COUNT() \
	do { \
		if (gazed::test::g_count_allocations) \
			++gazed::test::g_allocations; \
	} while (0)

extern "C" {
void *malloc(std::size_t n)
{
	GAZED_COUNT();
	return __libc_malloc(n);
}
void *calloc(std::size_t n, std::size_t size)
{
	GAZED_COUNT();
	return __libc_calloc(n, size);
}
void *realloc(void *p, std::size_t n)
{
	GAZED_COUNT();
	return __libc_realloc(p, n);
}
void *memalign(std::size_t alignment, std::size_t n)
{
	GAZED_COUNT();
	return __libc_memalign(alignment, n);
}
void *aligned_alloc(std::size_t alignment, std::size_t n)
{
	GAZED_COUNT();
	return __libc_memalign(alignment, n);
}
int posix_memalign(void **out, std::size_t alignment, std::size_t n)
{
	GAZED_COUNT();
	*out = __libc_memalign(alignment, n);
	return *out ? 0 : 12;
}
void free(void *p) { __libc_free(p); }
}
