#include "capture_thread.hpp"

#include <chrono>

namespace handtrack
{

namespace
{

using Clock = std::chrono::steady_clock;

std::int64_t to_ns(Clock::time_point t)
{
	return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

} // namespace

CaptureThread::CaptureThread(std::unique_ptr<FrameSource> source, FrameRing &ring,
			     const CaptureOptions &options, Reopen reopen)
    : source_(std::move(source)), ring_(ring), options_(options), reopen_(std::move(reopen)),
      size_(source_->size())
{
	if (!source_->can_wait()) {
		// A camera paces itself and cannot be held up.
		options_.wait_for_tracker = false;
		options_.paced = false;
	}
	if (source_->replays_recording())
		options_.wait_for_tracker = true; // a replay reproduces its run: it drops nothing
}

CaptureThread::~CaptureThread()
{
	request_stop();
	join();
}

void CaptureThread::start()
{
	if (thread_.joinable() || finished())
		return;
	thread_ = std::thread([this] { loop(); });
}

void CaptureThread::request_stop()
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		stop_ = true;
	}
	stop_flag_.store(true, std::memory_order_relaxed);
	{
		std::lock_guard<std::mutex> lock(mutex_);
		if (source_)
			source_->interrupt(); // a camera's read may be waiting for the device
	}
	wake_.notify_all();
	if (!thread_.joinable())
		finished_.store(true,
				std::memory_order_release); // never started: nothing will come
}

void CaptureThread::join()
{
	if (thread_.joinable())
		thread_.join();
}

std::string CaptureThread::error() const
{
	return finished() ? error_ : std::string();
}

CaptureThread::SourceState CaptureThread::source_state() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	return state_;
}

SourceCounters CaptureThread::source_counters() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	SourceCounters c = source_ ? source_->counters() : SourceCounters{};
	return c += closed_counts_;
}

void CaptureThread::set_live(bool live, const std::string &reason)
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		if (!live)
			state_.reason = reason;
		if (state_.live == live)
			return;
		state_.live = live;
		live_.store(live, std::memory_order_relaxed);
		if (!live)
			++state_.losses;
	}
	changes_.fetch_add(1, std::memory_order_acq_rel);
}

void CaptureThread::swap_source(std::unique_ptr<FrameSource> source)
{
	std::lock_guard<std::mutex> lock(mutex_);
	if (source_)
		closed_counts_ += source_->counters();
	source_ = std::move(source);
	if (stop_ && source_)
		source_->interrupt();
}

bool CaptureThread::recover()
{
	set_live(false, source_->lost_reason());
	swap_source(nullptr); // releases the device while it is away
	auto backoff = std::chrono::milliseconds(100);
	for (;;) {
		if (!sleep_until(Clock::now() + backoff))
			return false;
		std::string why;
		std::unique_ptr<FrameSource> source = reopen_(&why);
		if (source) {
			swap_source(std::move(source));
			return true; // live again once it delivers a frame
		}
		{
			std::lock_guard<std::mutex> lock(mutex_);
			state_.reason = why;
		}
		backoff = std::min<std::chrono::milliseconds>(backoff * 2,
							      std::chrono::milliseconds(2000));
	}
}

bool CaptureThread::sleep_until(Clock::time_point t)
{
	std::unique_lock<std::mutex> lock(mutex_);
	return !wake_.wait_until(lock, t, [this] { return stop_; });
}

void CaptureThread::loop()
{
	const double fps = source_->fps() > 0.0 ? source_->fps() : 30.0;
	const auto period = std::chrono::duration_cast<Clock::duration>(
		std::chrono::duration<double>(1.0 / fps));
	// The schedule starts when the first frame is ready, not before its read: a
	// slow first read would otherwise shorten the first period.
	Clock::time_point due{};
	// A replay is paced to its recorded stamps: frame i is due at anchor + (stamp_i -
	// anchor_stamp). The anchor moves when the stamps go back (a loop) or replay fell behind.
	Clock::time_point anchor{};
	std::int64_t anchor_stamp = 0, last_stamp = 0;
	bool anchored = false;
	std::int64_t sequence = 0;
	FrameInfo info;

	while (!stop_flag_.load(std::memory_order_relaxed)) {
		if (options_.max_frames >= 0 && sequence >= options_.max_frames)
			break;
		if (options_.wait_for_tracker) {
			// Polling is enough here: only recordings wait, and a millisecond of delay
			// per full ring costs them nothing but time.
			while (!ring_.writable() && !stop_flag_.load(std::memory_order_relaxed))
				std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		FrameRing::Slot *slot = ring_.begin_write();
		if (!source_->read(slot->image, info)) {
			if (source_->lost() && reopen_ &&
			    !stop_flag_.load(std::memory_order_relaxed)) {
				if (!recover())
					break;
				continue;
			}
			if (const std::string why = source_->end_error(); !why.empty()) {
				error_ = why; // a truncated recording: no loop over a broken file
				break;
			}
			if (!options_.loop || !reopen_)
				break;
			if (source_->rewind())
				continue;
			// The ended source is closed before the next is opened, so that the two
			// are never held at once.
			swap_source(nullptr);
			std::string why;
			std::unique_ptr<FrameSource> next = reopen_(&why);
			if (!next) {
				error_ = "cannot reopen the source to loop: " + why;
				break;
			}
			swap_source(std::move(next));
			continue;
		}
		if (!live_.load(std::memory_order_relaxed))
			set_live(true, {});
		if (slot->image.size() != size_ || slot->image.type() != CV_8UC3) {
			// The source gave another buffer; give the slot back its own shape so
			// the next read fills it again, and skip this frame.
			bad_frames_.fetch_add(1, std::memory_order_relaxed);
			slot->image.create(size_, CV_8UC3);
			continue;
		}
		const bool replay = source_->replays_recording();
		if (options_.paced && replay) {
			const auto now = Clock::now();
			if (!anchored || info.timestamp_ns < last_stamp) {
				anchor = now;
				anchor_stamp = info.timestamp_ns;
				anchored = true;
			}
			last_stamp = info.timestamp_ns;
			const auto at =
				anchor + std::chrono::nanoseconds(info.timestamp_ns - anchor_stamp);
			if (at > now) {
				if (!sleep_until(at))
					break;
			} else if (now - at > period) {
				anchor = now; // far behind: keep the intervals from here, no burst
				anchor_stamp = info.timestamp_ns;
			}
		} else if (options_.paced) {
			const auto now = Clock::now();
			if (due > now) {
				if (!sleep_until(due))
					break;
			} else if (now - due > period) {
				due = now; // far behind: start a new schedule instead of a burst
			}
			due += period;
		}
		slot->sequence = sequence++;
		// A camera stamps its frames when they are exposed, and a replay keeps the stamps
		// it recorded; a video file's or a scene's frame is "captured" when it is handed
		// on, after its pacing.
		const bool stamped = replay || !source_->can_wait();
		slot->timestamp_ns = stamped ? info.timestamp_ns : to_ns(Clock::now());
		ring_.end_write();
		captured_.fetch_add(1, std::memory_order_relaxed);
		if (options_.on_frame) {
			// After end_write: the tracker may already read the slot, but only this
			// thread writes it, and not before its next begin_write.
			RecordedFrame recorded;
			recorded.sequence = slot->sequence;
			recorded.t_capture_ns = slot->timestamp_ns;
			if (stamped && info.device_timestamp)
				recorded.t_device_ns = info.timestamp_ns;
			options_.on_frame(slot->image, recorded);
		}
	}
	finished_.store(true, std::memory_order_release);
}

} // namespace handtrack
