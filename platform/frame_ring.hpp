// Lock-free frame ring between the daemon's capture thread (the one producer) and its tracker
// thread (the one consumer), issue #3.
//
// Inputs: frames written by the producer into preallocated slots. Outputs: the oldest published
// frame not yet consumed. Policy: latest frame wins. A camera cannot be paused, so the producer
// never waits for the consumer; when every slot is taken the oldest unconsumed frame is dropped.
// State: N slots (2 <= N <= max_slots), each a cv::Mat of one size and type allocated at
// construction, plus one 64-bit atomic word holding the queue of published slots and the slot
// the consumer holds. Cost: begin_write, end_write and end_read are wait-free and never
// allocate (a producer CAS fails at most 2N + 1 times per call); begin_read is lock-free;
// wait_read sleeps in the kernel (futex) and the producer only ever issues a non-blocking wake.
//
// Write into the slot's existing buffer (copyTo, cv::VideoCapture::read and the like reuse it
// while size and type match): assigning another Mat to `image` would allocate and break the
// fixed-size contract.
#pragma once

#include <opencv2/core.hpp>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace handtrack
{

class FrameRing
{
public:
	struct Slot {
		cv::Mat image;
		std::int64_t sequence = 0;
		std::int64_t timestamp_ns = 0;
	};

	// Four bits per slot index in the state word (see frame_ring.cpp) leave room for 14.
	static constexpr std::size_t max_slots = 14;

	// Throws std::invalid_argument unless 2 <= slots <= max_slots and size is not empty:
	// both are programming errors, fixed where the ring is built.
	FrameRing(std::size_t slots, cv::Size size, int type);
	FrameRing(const FrameRing &) = delete;
	FrameRing &operator=(const FrameRing &) = delete;

	std::size_t capacity() const { return slot_count_; }

	// Producer thread only. begin_write returns the slot to fill (the same one again if called
	// twice without end_write); end_write publishes it (no-op without begin_write).
	Slot *begin_write();
	void end_write();
	// Producer thread only: whether begin_write would find a free slot instead of dropping the
	// oldest frame. A source that can wait (a recording) polls this to lose nothing; a camera
	// never does.
	bool writable() const;

	// Consumer thread only. begin_read returns the oldest published frame, or nullptr if none;
	// the slot stays the consumer's, and is never written, until end_read (called twice it
	// returns the held slot again). wait_read sleeps until begin_read would return a frame, or
	// the timeout passes; it returns whether one is there.
	const Slot *begin_read();
	void end_read();
	bool wait_read(std::chrono::milliseconds timeout);

	// Any thread; each counter is exact, but the three are read one after the other. When both
	// sides are idle, published() == consumed() + dropped() + ready(). A frame counts as
	// consumed when begin_read hands it out.
	std::int64_t published() const { return published_.load(std::memory_order_relaxed); }
	std::int64_t consumed() const { return consumed_.load(std::memory_order_relaxed); }
	std::int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
	std::size_t ready() const;

private:
	bool readable() const;

	std::size_t slot_count_;
	std::unique_ptr<Slot[]> slots_;

	// Separate cache lines: the shared word, each side's own state, and the wake-up pair, so
	// neither side's private writes invalidate the line the other is spinning on.
	alignas(64) std::atomic<std::uint64_t> state_;

	alignas(64) int writing_ = -1; // producer-private
	std::atomic<std::int64_t> published_{0};
	std::atomic<std::int64_t> dropped_{0};

	alignas(64) int held_ = -1; // consumer-private
	std::atomic<std::int64_t> consumed_{0};

	alignas(64) std::atomic<std::uint32_t> epoch_{0}; // futex word, bumped per publish
	std::atomic<std::uint32_t> waiting_{0};
};

} // namespace handtrack
