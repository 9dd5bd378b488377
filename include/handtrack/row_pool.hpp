// Splitting a per-row loop across the tracker thread and helper threads started once, so
// that a stage can use both cores without a task allocation per call (OpenCV's
// parallel_for_ allocates its tasks through TBB on every call).
#pragma once

#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace handtrack
{

class RowPool
{
public:
	// threads: the bands a loop is cut into; threads - 1 helpers are started here.
	explicit RowPool(int threads);
	~RowPool();
	RowPool(const RowPool &) = delete;
	RowPool &operator=(const RowPool &) = delete;

	int threads() const { return threads_; }
	// Calls body(context, band, begin, end) over [0, rows) cut into threads() bands of
	// nearly equal height, each band on whichever thread (the caller or a helper) claims it
	// first, so one thread may run several; returns when every band is done. A body keys
	// its scratch by band, never by thread. One run at a time.
	using Body = void (*)(void *context, int band, int begin, int end);
	void run(int rows, Body body, void *context);
	template <class F> void run(int rows, F &f)
	{
		run(
			rows,
			[](void *c, int band, int b, int e) { (*static_cast<F *>(c))(band, b, e); },
			&f);
	}

private:
	void helper();
	// Claims and runs bands of run generation until none is left.
	void work(long generation, int rows, Body body, void *context);
	static int band_start(int rows, int bands, int band);

	int threads_;
	std::mutex mutex_;
	std::condition_variable start_, done_;
	long generation_ = 0; // bumped per run, under mutex_
	int pending_ = 0;     // bands of this run not yet done
	int next_band_ = 0;   // the next band to claim
	bool stop_ = false;
	int rows_ = 0;
	Body body_ = nullptr;
	void *context_ = nullptr;
	std::vector<std::thread> helpers_;
};

} // namespace handtrack
