// The capture-to-tracker frame ring (platform/frame_ring.hpp): exact single-threaded behaviour
// worked out by hand, then two threads pushing frames through it as fast as they can.
#include "../platform/frame_ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <set>
#include <string>
#include <thread>
#include <vector>

using handtrack::FrameRing;

namespace
{

// A pattern that differs for every sequence in every byte, so a slot overwritten (even in part)
// by another frame fails the check.
std::uint8_t pattern_byte(std::int64_t sequence, std::size_t i)
{
	const auto s = static_cast<std::uint64_t>(sequence);
	return static_cast<std::uint8_t>(s * 37 + (s >> 8) * 101 + i * 11 + (i >> 8));
}

void write_frame(FrameRing::Slot &slot, std::int64_t sequence)
{
	slot.sequence = sequence;
	slot.timestamp_ns = sequence * 33'000'000;
	const std::size_t n = slot.image.total() * slot.image.elemSize();
	for (std::size_t i = 0; i < n; ++i)
		slot.image.data[i] = pattern_byte(sequence, i);
}

// Whether the slot holds frame `sequence` intact; the sequence field alone could be right while
// the pixels are another frame's.
bool frame_intact(const FrameRing::Slot &slot, std::int64_t sequence)
{
	if (slot.sequence != sequence || slot.timestamp_ns != sequence * 33'000'000)
		return false;
	const std::size_t n = slot.image.total() * slot.image.elemSize();
	for (std::size_t i = 0; i < n; ++i)
		if (slot.image.data[i] != pattern_byte(sequence, i))
			return false;
	return true;
}

void publish(FrameRing &ring, std::int64_t sequence)
{
	FrameRing::Slot *slot = ring.begin_write();
	ASSERT_NE(slot, nullptr);
	write_frame(*slot, sequence);
	ring.end_write();
}

// Reads one frame, checks it is `sequence` intact and releases it.
void expect_read(FrameRing &ring, std::int64_t sequence)
{
	const FrameRing::Slot *slot = ring.begin_read();
	ASSERT_NE(slot, nullptr) << "expected frame " << sequence;
	EXPECT_EQ(slot->sequence, sequence);
	EXPECT_TRUE(frame_intact(*slot, sequence)) << "frame " << sequence;
	ring.end_read();
}

void expect_counters(const FrameRing &ring, std::int64_t published, std::int64_t consumed,
		     std::int64_t dropped, std::size_t ready)
{
	EXPECT_EQ(ring.published(), published);
	EXPECT_EQ(ring.consumed(), consumed);
	EXPECT_EQ(ring.dropped(), dropped);
	EXPECT_EQ(ring.ready(), ready);
	EXPECT_EQ(ring.published(),
		  ring.consumed() + ring.dropped() + static_cast<std::int64_t>(ring.ready()));
}

const cv::Size vga(640, 480);

} // namespace

TEST(FrameRing, RejectsTooFewOrTooManySlotsAndEmptyFrames)
{
	EXPECT_THROW(FrameRing(0, vga, CV_8UC3), std::invalid_argument);
	EXPECT_THROW(FrameRing(1, vga, CV_8UC3), std::invalid_argument);
	EXPECT_THROW(FrameRing(FrameRing::max_slots + 1, vga, CV_8UC3), std::invalid_argument);
	EXPECT_THROW(FrameRing(4, cv::Size(0, 480), CV_8UC3), std::invalid_argument);
	EXPECT_NO_THROW(FrameRing(2, vga, CV_8UC3));
	EXPECT_NO_THROW(FrameRing(FrameRing::max_slots, cv::Size(4, 4), CV_8UC1));
}

TEST(FrameRing, SlotsArePreallocatedAndReused)
{
	FrameRing ring(3, vga, CV_8UC3);
	EXPECT_EQ(ring.capacity(), 3u);
	std::set<const std::uint8_t *> buffers;
	for (std::int64_t s = 0; s < 20; ++s) {
		FrameRing::Slot *slot = ring.begin_write();
		EXPECT_EQ(slot->image.size(), vga);
		EXPECT_EQ(slot->image.type(), CV_8UC3);
		buffers.insert(slot->image.data);
		write_frame(*slot, s);
		ring.end_write();
		if (s % 3 == 0) {
			const FrameRing::Slot *read = ring.begin_read();
			buffers.insert(read->image.data);
			ring.end_read();
		}
	}
	EXPECT_EQ(buffers.size(), 3u);
}

TEST(FrameRing, EmptyRingReturnsNullAndWaitTimesOut)
{
	FrameRing ring(4, vga, CV_8UC3);
	EXPECT_EQ(ring.begin_read(), nullptr);
	EXPECT_FALSE(ring.wait_read(std::chrono::milliseconds(0)));
	const auto start = std::chrono::steady_clock::now();
	EXPECT_FALSE(ring.wait_read(std::chrono::milliseconds(30)));
	EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(30));
	ring.end_read();  // nothing held: no effect
	ring.end_write(); // nothing being written: no effect
	expect_counters(ring, 0, 0, 0, 0);
}

TEST(FrameRing, FrameIsInvisibleUntilPublished)
{
	FrameRing ring(4, vga, CV_8UC3);
	FrameRing::Slot *slot = ring.begin_write();
	EXPECT_EQ(ring.begin_write(), slot); // still the same slot until end_write
	write_frame(*slot, 7);
	EXPECT_EQ(ring.begin_read(), nullptr);
	EXPECT_FALSE(ring.wait_read(std::chrono::milliseconds(0)));
	ring.end_write();
	EXPECT_TRUE(ring.wait_read(std::chrono::milliseconds(0)));
	const FrameRing::Slot *read = ring.begin_read();
	ASSERT_NE(read, nullptr);
	EXPECT_EQ(ring.begin_read(), read); // held until end_read
	EXPECT_TRUE(frame_intact(*read, 7));
	ring.end_read();
	expect_counters(ring, 1, 1, 0, 0);
}

TEST(FrameRing, DeliversInOrderWithoutDropsWhileThereIsRoom)
{
	FrameRing ring(4, vga, CV_8UC3);
	for (std::int64_t s = 0; s < 4; ++s)
		publish(ring, s);
	expect_counters(ring, 4, 0, 0, 4); // all four slots hold unconsumed frames
	for (std::int64_t s = 0; s < 4; ++s)
		expect_read(ring, s);
	EXPECT_EQ(ring.begin_read(), nullptr);
	expect_counters(ring, 4, 4, 0, 0);
}

TEST(FrameRing, FullRingDropsTheOldest)
{
	// Four slots, nobody reading: frames 0-3 fill them; each of frames 4-9 needs a slot and
	// takes the oldest one, so 0-5 are dropped (six) and 6-9 remain.
	FrameRing ring(4, vga, CV_8UC3);
	for (std::int64_t s = 0; s < 10; ++s)
		publish(ring, s);
	expect_counters(ring, 10, 0, 6, 4);
	for (std::int64_t s = 6; s < 10; ++s)
		expect_read(ring, s);
	EXPECT_EQ(ring.begin_read(), nullptr);
	expect_counters(ring, 10, 4, 6, 0);
}

TEST(FrameRing, WritableSaysWhetherTheNextWriteWouldDrop)
{
	// Three slots: writable while a slot is free; full after three unread frames; a held
	// slot is not free; end_read frees it again.
	FrameRing ring(3, vga, CV_8UC3);
	for (std::int64_t s = 0; s < 3; ++s) {
		EXPECT_TRUE(ring.writable()) << s;
		publish(ring, s);
	}
	EXPECT_FALSE(ring.writable());
	ASSERT_NE(ring.begin_read(), nullptr); // frame 0 held, 1 and 2 queued
	EXPECT_FALSE(ring.writable());
	ring.end_read();
	EXPECT_TRUE(ring.writable());
	ring.begin_write(); // the producer's own slot counts as writable
	EXPECT_TRUE(ring.writable());
	ring.end_write();
	EXPECT_FALSE(ring.writable());
	expect_counters(ring, 4, 1, 0, 3);
}

TEST(FrameRing, HeldSlotIsNeverOverwritten)
{
	// Three slots. Frames 0-2 fill them; the consumer takes 0 and keeps it. Frame 3 finds no
	// free slot and drops 1; frame 4 drops 2. Frame 0's slot is untouched throughout. Once it
	// is released, frame 5 goes into it without a drop: 3, 4, 5 remain.
	FrameRing ring(3, vga, CV_8UC3);
	for (std::int64_t s = 0; s < 3; ++s)
		publish(ring, s);
	const FrameRing::Slot *held = ring.begin_read();
	ASSERT_NE(held, nullptr);
	EXPECT_EQ(held->sequence, 0);

	for (std::int64_t s = 3; s < 5; ++s) {
		FrameRing::Slot *slot = ring.begin_write();
		EXPECT_NE(slot, held);
		write_frame(*slot, s);
		ring.end_write();
	}
	expect_counters(ring, 5, 1, 2, 2);
	EXPECT_TRUE(frame_intact(*held, 0));
	ring.end_read();

	FrameRing::Slot *slot = ring.begin_write();
	EXPECT_EQ(slot, held); // the only free slot
	write_frame(*slot, 5);
	ring.end_write();
	expect_counters(ring, 6, 1, 2, 3);
	for (std::int64_t s = 3; s < 6; ++s)
		expect_read(ring, s);
	expect_counters(ring, 6, 4, 2, 0);
}

TEST(FrameRing, TwoSlotsKeepOnlyTheNewestWhileOneIsHeld)
{
	// Two slots, one held: the other is the only one to write into, so from frame 2 on each
	// write drops the frame queued before it (1, 2 and 3); 4 remains.
	FrameRing ring(2, vga, CV_8UC3);
	publish(ring, 0);
	const FrameRing::Slot *held = ring.begin_read();
	ASSERT_NE(held, nullptr);
	for (std::int64_t s = 1; s < 5; ++s)
		publish(ring, s);
	expect_counters(ring, 5, 1, 3, 1);
	EXPECT_TRUE(frame_intact(*held, 0));
	ring.end_read();
	expect_read(ring, 4);
	expect_counters(ring, 5, 2, 3, 0);
}

TEST(FrameRing, WaitReadWakesOnPublish)
{
	FrameRing ring(4, cv::Size(4, 4), CV_8UC1);
	std::thread producer([&ring] {
		std::this_thread::sleep_for(std::chrono::milliseconds(50));
		publish(ring, 1);
	});
	const auto start = std::chrono::steady_clock::now();
	EXPECT_TRUE(ring.wait_read(std::chrono::seconds(10)));
	// Woken by the publish, not by the timeout.
	EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
	producer.join();
	expect_read(ring, 1);
}

namespace
{

// Frames through the stress tests; FRAME_RING_STRESS_FRAMES lowers it under ThreadSanitizer.
std::int64_t stress_frames(std::int64_t fallback)
{
	const char *env = std::getenv("FRAME_RING_STRESS_FRAMES");
	return env != nullptr ? std::stoll(env) : fallback;
}

// One thread publishes 0..frames-1 as fast as it can; the other reads, sleeping in wait_read
// when the ring is empty. Every frame it sees must be intact and newer than the last; the last
// frame is never dropped (no write follows it), so the consumer must end on it.
void stress(std::size_t slots, std::int64_t frames)
{
	FrameRing ring(slots, cv::Size(4, 4), CV_8UC1);
	std::atomic<bool> done{false};

	std::thread producer([&] {
		for (std::int64_t s = 0; s < frames; ++s) {
			FrameRing::Slot *slot = ring.begin_write();
			write_frame(*slot, s);
			ring.end_write();
		}
		done.store(true, std::memory_order_release);
	});

	std::int64_t last = -1;
	std::int64_t seen = 0;
	std::int64_t bad = 0;
	for (;;) {
		const FrameRing::Slot *slot = ring.begin_read();
		if (slot == nullptr) {
			if (done.load(std::memory_order_acquire) && ring.begin_read() == nullptr)
				break;
			ring.wait_read(std::chrono::milliseconds(1));
			continue;
		}
		const std::int64_t s = slot->sequence;
		if (s <= last || !frame_intact(*slot, s))
			++bad;
		last = s;
		++seen;
		ring.end_read();
	}
	producer.join();

	EXPECT_EQ(bad, 0);
	EXPECT_EQ(last, frames - 1);
	EXPECT_EQ(ring.published(), frames);
	EXPECT_EQ(ring.consumed(), seen);
	EXPECT_EQ(ring.published(), ring.consumed() + ring.dropped());
	EXPECT_EQ(ring.ready(), 0u);
	std::cout << "[ stress   ] " << slots << " slots, " << frames << " frames: " << seen
		  << " consumed, " << ring.dropped() << " dropped\n";
}

} // namespace

TEST(FrameRing, StressFourSlots)
{
	stress(4, stress_frames(2'000'000));
}

TEST(FrameRing, StressTwoSlots)
{
	stress(2, stress_frames(2'000'000));
}
