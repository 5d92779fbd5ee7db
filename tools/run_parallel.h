// Runs body(0..count-1) on `threads` threads (the caller's among them),
// taking indices from one atomic counter: the trainers' parallel_for. What a
// body computes must not depend on which thread runs it, so a model does not
// depend on the thread count. Offline code.
#pragma once

#include <atomic>
#include <functional>
#include <thread>
#include <vector>

namespace gazed::tools {

inline void run_parallel(int count, int threads, const std::function<void(int)> &body)
{
	std::atomic<int> next{ 0 };
	const auto work = [&]() {
		for (int i = next++; i < count; i = next++)
			body(i);
	};
	std::vector<std::thread> pool;
	for (int t = 1; t < threads; ++t)
		pool.emplace_back(work);
	work();
	for (std::thread &thread : pool)
		thread.join();
}

} // namespace gazed::tools
