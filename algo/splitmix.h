// splitmix64: a small, fully specified generator. Data and models made from a
// seed must not change with the standard library's engines or distributions.
#pragma once

#include <cstdint>

namespace gazed::algo {

struct SplitMix64 {
	std::uint64_t state = 0;

	std::uint64_t next()
	{
		std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
		z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
		z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
		return z ^ (z >> 31);
	}
	// Uniform in [lo, hi] (modulo bias, negligible for small ranges).
	int in(int lo, int hi) { return lo + static_cast<int>(next() % std::uint64_t(hi - lo + 1)); }
	// Uniform in [0, 1).
	double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
	double range(double low, double high) { return low + (high - low) * uniform(); }
};

} // namespace gazed::algo
