// The tracking pipeline (configuration T): face -> skin model -> background
// subtraction -> foreground-skin -> clusters -> association -> hands, with
// the stationary-hand repair. One frame in, one FrameResult out.
#pragma once

#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"
#include "handtrack/types.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace handtrack
{

// Intermediate images of the last frame, for tests and the overlay.
struct TrackerDebug {
	cv::Mat frame; // at processing size
	cv::Mat skin_prob, skin, foreground, fg_skin, labels;
};

// The parts of a frame's time, in pipeline order (TrackerStats::stage_seconds).
enum class Stage : int {
	Resize,     // to the processing width
	Colour,     // grey and colour bins (or HSV)
	Face,       // the cascade
	Skin,       // model update and back-projection
	Background, // MOG2
	Clusters,   // masks, labelling with moments, association (twice when repaired)
	Hands,      // update, detector, start candidates, report
	Count
};
const char *stage_name(Stage s);

// What the frames so far cost, for the tools' reports (not for tests).
struct TrackerStats {
	std::int64_t frames = 0;
	double seconds = 0.0;               // in process()
	double learning_seconds = 0.0;      // of which in the learning phase (DTL)
	std::int64_t sift_runs = 0;         // SIFT extractions (DTL)
	std::int64_t deferred_learning = 0; // learning frames finish_learning() did
	// Per Stage; the learning phase is counted in Hands and, apart, in learning_seconds.
	std::array<double, std::size_t(Stage::Count)> stage_seconds{};
	long face_full_searches = 0, face_local_searches = 0;
	// Heap allocations per Stage, counted only while an allocation probe is set.
	std::array<long long, std::size_t(Stage::Count)> stage_allocations{};
};

// For bench/allocations: a function returning how many heap allocations the process has made
// so far. While one is set, every Tracker counts each stage's share in
// TrackerStats::stage_allocations; null (the default) costs one test per stage.
using AllocationProbe = long long (*)();
void set_allocation_probe(AllocationProbe probe);

class Tracker
{
public:
	// Returns null (with *error) when a stage cannot start (missing cascade).
	static std::unique_ptr<Tracker> create(const Config &config, std::string *error);
	~Tracker();

	// bgr: CV_8UC3 frame. Positions in the result are in this frame's pixels.
	FrameResult process(const cv::Mat &bgr);
	// process(), but in DTL the frame's learning (SIFT on the tracked hands, their databases
	// updated) is left for finish_learning() when nothing in the result depends on it: when
	// no hand is to be started or re-acquired this frame. A caller that publishes first (the
	// daemon) calls finish_learning() after, so a learning frame's latency leaves out its 1 to
	// 3 ms of learning. Learning may read bgr (learning.source_resolution), so bgr must stay
	// valid and unchanged until finish_learning() or the next process*() call, which finishes
	// what is left first (reset() drops it): the tracks are process()'s, frame for frame.
	FrameResult process_deferring_learning(const cv::Mat &bgr);
	void finish_learning();
	// True while a learning frame's learning waits for finish_learning().
	bool learning_pending() const;
	const TrackerDebug &debug() const;
	// The clusters of the last frame that survived the filters (debug().labels holds their
	// labels), at processing size: what the overlay draws. A reference to the tracker's own
	// list, so it costs nothing and is valid until the next process().
	const std::vector<Cluster> &clusters() const;
	const TrackerStats &stats() const;
	const Config &config() const;
	void reset();

private:
	Tracker();
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace handtrack
