#include "handtrack/row_pool.hpp"

#include <algorithm>

namespace handtrack
{

RowPool::RowPool(int threads) : threads_(std::max(1, threads))
{
	helpers_.reserve(size_t(threads_ - 1));
	for (int band = 1; band < threads_; ++band)
		helpers_.emplace_back([this, band] { helper(band); });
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
	{
		std::lock_guard<std::mutex> lock(mutex_);
		rows_ = rows;
		body_ = body;
		context_ = context;
		pending_ = threads_ - 1;
		++generation_;
	}
	start_.notify_all();
	body(context, 0, 0, band_start(rows, threads_, 1));
	std::unique_lock<std::mutex> lock(mutex_);
	done_.wait(lock, [this] { return pending_ == 0; });
}

void RowPool::helper(int band)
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
		body(context, band, band_start(rows, threads_, band),
		     band_start(rows, threads_, band + 1));
		lock.lock();
		if (--pending_ == 0)
			done_.notify_one();
	}
}

} // namespace handtrack
