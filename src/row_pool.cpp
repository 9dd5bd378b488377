#include "handtrack/row_pool.hpp"

#include <algorithm>

namespace handtrack
{

RowPool::RowPool(int threads) : threads_(std::max(1, threads))
{
	helpers_.reserve(size_t(threads_ - 1));
	for (int i = 1; i < threads_; ++i)
		helpers_.emplace_back([this] { helper(); });
}

RowPool::~RowPool()
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		stop_ = true;
	}
	start_.notify_all();
	for (std::thread &t : helpers_)
		t.join();
}

int RowPool::band_start(int rows, int bands, int band)
{
	return int((long long)rows * band / bands);
}

void RowPool::run(int rows, Body body, void *context)
{
	if (threads_ == 1 || rows < threads_) {
		body(context, 0, 0, rows);
		return;
	}
	long generation;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		rows_ = rows;
		body_ = body;
		context_ = context;
		pending_ = threads_;
		next_band_ = 0;
		generation = ++generation_;
	}
	start_.notify_all();
	work(generation, rows, body, context);
	std::unique_lock<std::mutex> lock(mutex_);
	done_.wait(lock, [this] { return pending_ == 0; });
}

void RowPool::work(long generation, int rows, Body body, void *context)
{
	// Bands go to whichever thread is free first: a helper the scheduler has not woken yet
	// (on two cores shared with the daemon's clients) does not hold up the run, the caller
	// takes its band. A claim is checked against the run it was woken for, so a helper late
	// from one run never takes a band of the next with the last run's body.
	for (;;) {
		int band;
		{
			std::lock_guard<std::mutex> lock(mutex_);
			if (generation_ != generation || next_band_ >= threads_)
				return;
			band = next_band_++;
		}
		body(context, band, band_start(rows, threads_, band),
		     band_start(rows, threads_, band + 1));
		std::lock_guard<std::mutex> lock(mutex_);
		if (--pending_ == 0)
			done_.notify_one();
	}
}

void RowPool::helper()
{
	long seen = 0;
	std::unique_lock<std::mutex> lock(mutex_);
	for (;;) {
		start_.wait(lock, [&] { return stop_ || generation_ != seen; });
		if (stop_)
			return;
		seen = generation_;
		const int rows = rows_;
		auto *body = body_;
		void *context = context_;
		lock.unlock();
		work(seen, rows, body, context);
		lock.lock();
	}
}

} // namespace handtrack
