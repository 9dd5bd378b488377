// Design: the whole shared state is one 64-bit atomic word, so every hand-over of a slot is a
// single atomic read-modify-write and the proof is about one sequential state machine.
//
//   bits 0-3   number of published, unconsumed frames (the ready queue), 0..N
//   bits 4-7   index of the slot the consumer holds, or 15 for none
//   bits 8-63  ready queue, four bits per slot index, oldest in bits 8-11
//
// The slot the producer is filling is in none of these: it is the producer's private writing_.
// A slot is "free" when it is in neither the word nor writing_. Only the producer turns a free
// slot into its own (begin_write), and only the producer appends to the queue (end_write). The
// consumer pops the queue head into bits 4-7 (begin_read) and clears bits 4-7 (end_read); the
// producer may also pop the queue head, into writing_ (begin_write with no free slot = drop).
//
// Proof sketch.
// (1) Ownership. Every transition moves one index between exactly two of {free, writing_,
//     queue, held}, so each of the N slots is in exactly one place; in particular the consumer
//     reads only the slot in bits 4-7, which the producer never writes: it writes only
//     writing_, which came either from a free slot (in no field of the word) or from the queue
//     head, popped by CAS, so it cannot also become the held one. A slot being read is never
//     overwritten, and each published frame is either consumed or dropped exactly once (the
//     CAS on the head decides who had it).
// (2) A drop always has something to drop. In begin_write the producer holds no slot, so
//     N = queue + held + free; with no free slot the queue has N - 1 >= 1 frames.
// (3) Order. The queue is FIFO and both poppers take its head, so the consumer sees frames in
//     publication order, minus the dropped ones, which are always the oldest.
// (4) Visibility. The pixels are plain memory handed over through the word: end_write's CAS is a
//     release and begin_read's an acquire; end_read's RMW is a release and every producer read
//     of the word that may hand it a slot is an acquire. Every write to the word is an RMW, so
//     a later RMW by either side continues the release sequence: an acquire synchronises with
//     the release that handed over the slot even if it reads a later value. So the producer's
//     writes happen before the consumer's reads of the same frame, and the consumer's reads of
//     a slot happen before the producer's next writes to it. No torn frame, no data race.
// (5) Progress. The consumer changes the word at most twice per frame it takes, and while the
//     producer is inside one call the queue does not grow, so the producer's (strong) CAS fails
//     at most 2N + 1 times per call: wait-free. begin_read may retry while the producer keeps
//     publishing (lock-free), which is the side that can afford it.
//
// Why not a queue of indices plus a free list: the drop makes the producer a second popper of
// the ready queue, and the proof that a stale consumer never reads a recycled queue cell needs
// cross-thread counting; one word needs none of that. The price is N <= 14.
//
// Waiting: std::atomic::wait has no timeout, and a condition variable needs the producer to take
// the consumer's mutex to avoid a lost wake-up. A futex has both: the consumer sleeps on epoch_
// only if it is unchanged (the kernel checks that atomically), and the producer's wake is a
// non-blocking system call it makes only when the consumer says it is waiting.
#include "frame_ring.hpp"

#include <algorithm>
#include <bit>
#include <stdexcept>
#include <string>
#include <thread>

#ifdef __linux__
#include <ctime>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace handtrack
{

namespace
{

constexpr std::uint64_t count_mask = 0xF;
constexpr int held_shift = 4;
constexpr std::uint64_t held_none = 0xF;
constexpr std::uint64_t held_mask = held_none << held_shift;
constexpr int queue_shift = 8;

std::size_t queue_count(std::uint64_t word)
{
	return static_cast<std::size_t>(word & count_mask);
}

std::uint64_t queue_head(std::uint64_t word)
{
	return (word >> queue_shift) & 0xF;
}

// The word with the queue head removed; the held field is left as it is.
std::uint64_t pop_head(std::uint64_t word)
{
	const std::uint64_t queue = (word >> queue_shift) >> 4;
	return (queue << queue_shift) | (word & held_mask) | (queue_count(word) - 1);
}

std::uint64_t push_tail(std::uint64_t word, std::uint64_t index)
{
	const std::size_t n = queue_count(word);
	const int shift = queue_shift + 4 * static_cast<int>(n);
	const std::uint64_t cleared = word & ~(std::uint64_t{0xF} << shift) & ~count_mask;
	return cleared | (index << shift) | (n + 1);
}

// Slots named in the word (queued or held), as a bit per slot index.
unsigned named_slots(std::uint64_t word)
{
	unsigned named = 0;
	const std::size_t n = queue_count(word);
	for (std::size_t i = 0; i < n; ++i)
		named |= 1u << ((word >> (queue_shift + 4 * i)) & 0xF);
	const std::uint64_t held = (word >> held_shift) & 0xF;
	if (held != held_none)
		named |= 1u << held;
	return named;
}

// Single-writer counters: a load and a store are enough, and cheaper than a locked add.
void bump(std::atomic<std::int64_t> &counter)
{
	counter.store(counter.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t) &&
		      std::atomic<std::uint32_t>::is_always_lock_free,
	      "the futex needs the atomic's own 32 bits");

void sleep_while_equal(std::atomic<std::uint32_t> &word, std::uint32_t seen,
		       std::chrono::nanoseconds timeout)
{
#ifdef __linux__
	timespec ts{};
	ts.tv_sec = static_cast<time_t>(timeout.count() / 1000000000);
	ts.tv_nsec = static_cast<long>(timeout.count() % 1000000000);
	// EINTR, EAGAIN (changed already) and ETIMEDOUT all send the caller back to re-check.
	syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(&word), FUTEX_WAIT_PRIVATE, seen, &ts,
		nullptr, 0);
#else
	(void)word;
	(void)seen;
	std::this_thread::sleep_for(
		std::min<std::chrono::nanoseconds>(timeout, std::chrono::milliseconds(1)));
#endif
}

void wake_one(std::atomic<std::uint32_t> &word)
{
#ifdef __linux__
	syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(&word), FUTEX_WAKE_PRIVATE, 1, nullptr,
		nullptr, 0);
#else
	(void)word;
#endif
}

} // namespace

FrameRing::FrameRing(std::size_t slots, cv::Size size, int type)
    : slot_count_(slots), state_(held_mask)
{
	if (slots < 2 || slots > max_slots)
		throw std::invalid_argument("FrameRing: " + std::to_string(slots) +
					    " slots, allowed 2.." + std::to_string(max_slots));
	if (size.width <= 0 || size.height <= 0)
		throw std::invalid_argument("FrameRing: empty frame size");
	slots_ = std::make_unique<Slot[]>(slots);
	for (std::size_t i = 0; i < slots; ++i)
		slots_[i].image.create(size, type);
}

FrameRing::Slot *FrameRing::begin_write()
{
	if (writing_ >= 0)
		return &slots_[writing_];
	// Acquire: a slot the consumer has just released (end_read, a release) is free here, and we
	// are about to overwrite the pixels it read.
	std::uint64_t word = state_.load(std::memory_order_acquire);
	for (;;) {
		const unsigned all = (1u << slot_count_) - 1;
		const unsigned free = all & ~named_slots(word);
		if (free != 0) {
			// No CAS: only this thread takes free slots, so it stays free.
			writing_ = std::countr_zero(free);
			return &slots_[writing_];
		}
		// Full: take the oldest frame's slot. Acquire on failure for the same reason as the
		// load above (the new word may show a released slot); on success the slot was last
		// written by this thread, and last read before an earlier acquire handed it to us.
		// Strong, not weak: a spurious failure would break the bound on retries.
		if (state_.compare_exchange_strong(word, pop_head(word), std::memory_order_acquire,
						   std::memory_order_acquire)) {
			writing_ = static_cast<int>(queue_head(word));
			bump(dropped_);
			return &slots_[writing_];
		}
	}
}

bool FrameRing::writable() const
{
	if (writing_ >= 0)
		return true;
	const unsigned all = (1u << slot_count_) - 1;
	return (all & ~named_slots(state_.load(std::memory_order_acquire))) != 0;
}

void FrameRing::end_write()
{
	if (writing_ < 0)
		return;
	const auto index = static_cast<std::uint64_t>(writing_);
	std::uint64_t word = state_.load(std::memory_order_relaxed);
	// Release: the pixels, sequence and timestamp become visible with the queue entry. Relaxed
	// on failure: the reloaded word is only used to build the next attempt.
	while (!state_.compare_exchange_strong(word, push_tail(word, index),
					       std::memory_order_release,
					       std::memory_order_relaxed)) {
	}
	writing_ = -1;
	bump(published_);
	// Seq_cst on both sides of the wake-up (the consumer stores waiting_, then loads epoch_):
	// either the consumer's load sees this increment, or our load sees it waiting and wakes it.
	epoch_.fetch_add(1, std::memory_order_seq_cst);
	// Clearing the flag makes it one system call per sleep, not one per frame while the
	// consumer is waking up; the consumer sets it again before every sleep.
	if (waiting_.load(std::memory_order_seq_cst) != 0 &&
	    waiting_.exchange(0, std::memory_order_seq_cst) != 0)
		wake_one(epoch_);
}

const FrameRing::Slot *FrameRing::begin_read()
{
	if (held_ >= 0)
		return &slots_[held_];
	// Relaxed: the CAS below checks the value; an empty word needs no ordering to say "none".
	std::uint64_t word = state_.load(std::memory_order_relaxed);
	for (;;) {
		if (queue_count(word) == 0)
			return nullptr;
		const std::uint64_t head = queue_head(word);
		const std::uint64_t next = (pop_head(word) & ~held_mask) | (head << held_shift);
		// Acquire: pairs with end_write's release (through the release sequence) so the
		// producer's writes to this slot are visible. Relaxed on failure: we retry.
		if (state_.compare_exchange_weak(word, next, std::memory_order_acquire,
						 std::memory_order_relaxed)) {
			held_ = static_cast<int>(head);
			bump(consumed_);
			return &slots_[held_];
		}
	}
}

void FrameRing::end_read()
{
	if (held_ < 0)
		return;
	// The producer never touches the held field, so setting it to "none" needs no CAS loop.
	// Release: our reads of the slot happen before the producer's acquire that sees it free.
	state_.fetch_or(held_mask, std::memory_order_release);
	held_ = -1;
}

bool FrameRing::readable() const
{
	return held_ >= 0 || queue_count(state_.load(std::memory_order_relaxed)) != 0;
}

bool FrameRing::wait_read(std::chrono::milliseconds timeout)
{
	if (readable())
		return true;
	const auto deadline = std::chrono::steady_clock::now() + timeout;
	bool ok = false;
	for (;;) {
		waiting_.store(1, std::memory_order_seq_cst);
		// Read the epoch before the word: a publish after this load changes the epoch, so
		// the kernel refuses to sleep, or wakes us since waiting_ is set.
		const std::uint32_t seen = epoch_.load(std::memory_order_seq_cst);
		if (readable()) {
			ok = true;
			break;
		}
		const auto now = std::chrono::steady_clock::now();
		if (now >= deadline)
			break;
		sleep_while_equal(epoch_, seen, deadline - now);
	}
	waiting_.store(0, std::memory_order_relaxed);
	return ok;
}

std::size_t FrameRing::ready() const
{
	return queue_count(state_.load(std::memory_order_relaxed));
}

} // namespace handtrack
