#include "handtrack/tracker.hpp"

#include "handtrack/association.hpp"
#include "handtrack/background_model.hpp"
#include "handtrack/clusters.hpp"
#include "handtrack/colour_bins.hpp"
#include "handtrack/downscale.hpp"
#include "handtrack/face_detector.hpp"
#include "handtrack/face_zone.hpp"
#include "handtrack/hand_detector.hpp"
#include "handtrack/hand_learner.hpp"
#include "handtrack/hand_tracker.hpp"
#include "handtrack/mask_fill.hpp"
#include "handtrack/morphology.hpp"
#include "handtrack/row_pool.hpp"
#include "handtrack/skin_model.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>

namespace handtrack
{

namespace
{
std::atomic<AllocationProbe> g_allocation_probe{nullptr};
} // namespace

void set_allocation_probe(AllocationProbe probe)
{
	g_allocation_probe.store(probe, std::memory_order_relaxed);
}

struct Tracker::Impl {
	explicit Impl(const Config &c)
	    : config(c), rows(std::max(1, cv::getNumThreads())),
	      face(c.face, c.kernels == Kernels::Fast, &rows), skin(c.skin, c.kernels),
	      background(c.background, c.kernels, &rows),
	      clusters(c.clusters, c.tracking.ellipse_scale, c.kernels == Kernels::Fast),
	      hands(c.tracking, c.kernels)
	{
		const int r = c.clusters.fill_skin_radius;
		if (r > 0)
			fill_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE,
								cv::Size(2 * r + 1, 2 * r + 1));
		if (c.kernels == Kernels::Fast && r > 0)
			fill = std::make_unique<Morphology>(fill_kernel);
		// The per-cluster lists, past any real frame's count of clusters (the eval clips'
		// frames have at most a few dozen): a frame with more grows them, once.
		constexpr size_t clusters_reserved = 64;
		for (std::vector<int> *v :
		     {&pool, &votes, &candidates, &moving, &hand_votes[0], &hand_votes[1]})
			v->reserve(clusters_reserved);
		found.reserve(clusters_reserved);
		init_found.reserve(clusters_reserved);
		hand_scores.reserve(clusters_reserved);
	}

	Config config;
	RowPool rows; // the fast stages' helper threads (OpenCV's thread count)
	FaceDetector face;
	SkinModel skin;
	BackgroundModel background;
	ClusterFinder clusters;
	HandTracker hands;
	std::unique_ptr<HandDetector> detector; // DT and DTL
	std::unique_ptr<HandLearner> learner;   // DTL
	std::array<int, 2> verify_misses{0, 0};
	std::array<HandEvent, 2> events{};
	std::array<std::int64_t, 2> lost_for{0, 0}; // frames since the hand was last active
	std::vector<int> pool, votes;
	std::vector<int> learning_clusters = std::vector<int>(2); // learn_hands()'s regions
	std::array<std::vector<int>, 2> hand_votes;               // recover()'s, per hand
	TrackerStats stats;

	std::int64_t frame = 0;
	TrackerDebug dbg;
	cv::Mat filled, fill_kernel;
	std::unique_ptr<Morphology> fill;     // [fast] the closing without OpenCV's allocations
	std::unique_ptr<ColourBinner> binner; // fast kernels
	std::vector<std::int32_t> bin_counts;
	cv::Mat bins;
	cv::Mat grey, hsv, repair_mask, zone_mask, outside_zone, motion, init_labels;
	std::vector<Cluster> init_found;
	std::vector<int> candidates, moving;
	cv::Mat raw_foreground;

	// Per cluster, its pixels that MOG2 calls foreground.
	void count_moving(const cv::Mat &labels, const std::vector<Cluster> &cs,
			  std::vector<int> &out) const
	{
		out.assign(cs.size(), 0);
		for (int y = 0; y < labels.rows; ++y) {
			const int *l = labels.ptr<int>(y);
			const uchar *f = raw_foreground.ptr<uchar>(y);
			for (int x = 0; x < labels.cols; ++x)
				if (l[x] && f[x])
					++out[l[x] - 1];
		}
	}

	// mask |= NOT face zone: outside the zone, skin alone counts.
	void or_outside_zone(cv::Mat &mask)
	{
		cv::bitwise_not(zone_mask, outside_zone);
		cv::bitwise_or(mask, outside_zone, mask);
	}
	const cv::Mat *source_frame = nullptr; // this frame before resizing
	double source_scale = 1.0;             // processing pixels per source pixel

	bool is_hand(const Cluster &c) { return hand_score(c) >= config.detection.threshold; }

	float hand_score(const Cluster &c)
	{
		if (config.detection.source_resolution && source_scale != 1.0) {
			// The patch from the frame as captured: a hand of 25 processing
			// pixels may have 80 source pixels of texture.
			const double k = 1.0 / source_scale;
			const cv::Rect box(int(c.box.x * k), int(c.box.y * k),
					   int(std::ceil(c.box.width * k)),
					   int(std::ceil(c.box.height * k)));
			return detector->score(*source_frame, box, config.detection.box_margin);
		}
		return detector->score(dbg.frame, c.box, config.detection.box_margin);
	}

	// DT: a tracked hand whose own cluster the detector keeps calling no hand
	// is dropped, so it restarts from a cluster that is one. While both hands
	// share a cluster it is not asked: crossed hands are not in the training set.
	void verify_hands(std::int64_t frame_index)
	{
		const DetectionConfig &dc = config.detection;
		if (dc.verify_misses == 0 || frame_index % dc.verify_every != 0)
			return;
		// Shared as the association left it, before either hand is dropped here.
		const bool shared = hands.active(Side::Right) && hands.active(Side::Left) &&
				    assoc.cluster[0] >= 0 && assoc.cluster[0] == assoc.cluster[1];
		for (Side s : kSides) {
			const int h = index(s);
			const int c = assoc.cluster[h];
			if (!hands.active(s) || c < 0 || shared) {
				verify_misses[h] = 0;
				continue;
			}
			if (is_hand(found[c])) {
				verify_misses[h] = 0;
			} else if (++verify_misses[h] >= dc.verify_misses) {
				hands.lose(s);
				verify_misses[h] = 0;
			}
		}
	}

	// DT: only clusters the detector calls a hand may start one; their scores
	// weigh the start rule's choice.
	std::vector<float> hand_scores;
	void keep_hand_candidates(const std::vector<Cluster> &cs)
	{
		hand_scores.assign(cs.size(), 0.0f);
		for (int ci : candidates)
			hand_scores[size_t(ci)] = hand_score(cs[size_t(ci)]);
		if (config.detection.start_only_hands)
			std::erase_if(candidates, [&](int ci) {
				return hand_scores[size_t(ci)] < config.detection.threshold;
			});
	}

	std::optional<FaceZone> zone;
	std::vector<Cluster> found;
	Association assoc;
	std::array<std::optional<Ellipse>, 2> predicted;

	// DTL: where a prediction meets several clusters, the detector decides if
	// it calls exactly one a hand; otherwise the hand's features vote, and
	// the winner's features join its database. No vote (an empty database,
	// a tie, no match) leaves rule 3's choice.
	void choose_by_votes()
	{
		for (Side s : kSides) {
			const int h = index(s);
			if (!predicted[h])
				continue;
			assoc.sharing(h, pool);
			// The other hand's cluster stays out unless rule 3 gave it to
			// both: a vote must not pull a hand onto the other's hand.
			const int theirs = assoc.cluster[1 - h];
			if (theirs != assoc.cluster[h])
				std::erase(pool, theirs);
			if (pool.size() < 2)
				continue;
			if (detector && config.learning.detector_decides) {
				int hands_seen = 0, hand = -1;
				for (int ci : pool)
					if (is_hand(found[size_t(ci)])) {
						++hands_seen;
						hand = ci;
					}
				if (hands_seen == 1) {
					assoc.take(h, hand);
					learner->learn(s, dbg.labels, found[size_t(hand)]);
					continue;
				}
			}
			if (!learner->database(s).empty())
				learner->extract(dbg.labels, found, pool);
			learner->vote(s, dbg.labels, found, pool, votes);
			const int best = unique_best(votes, 1);
			if (best < 0)
				continue;
			// Overturning rule 3 takes vote_margin times its choice's votes,
			// and at least overturn_min_votes.
			const auto ruled = std::find(pool.begin(), pool.end(), assoc.cluster[h]);
			const int ruled_votes =
				ruled == pool.end() ? 0 : votes[size_t(ruled - pool.begin())];
			if (pool[size_t(best)] != assoc.cluster[h] &&
			    (votes[size_t(best)] < config.learning.vote_margin * ruled_votes ||
			     votes[size_t(best)] < config.learning.overturn_min_votes))
				continue;
			assoc.take(h, pool[size_t(best)]);
			events[h] = HandEvent::Voted;
			learner->learn(s, dbg.labels, found[size_t(pool[size_t(best)])]);
		}
	}

	// The index of the largest value if it is at least at_least and no other equals it.
	static int unique_best(const std::vector<int> &values, int at_least)
	{
		int best = -1;
		bool tie = false;
		for (size_t i = 0; i < values.size(); ++i) {
			if (best < 0 || values[i] > values[size_t(best)]) {
				best = int(i);
				tie = false;
			} else if (values[i] == values[size_t(best)]) {
				tie = true;
			}
		}
		return best >= 0 && !tie && values[size_t(best)] >= at_least ? best : -1;
	}

	// DTL: each tracked hand the detector confirms, alone in its cluster,
	// teaches its database (every learn_every frames).
	void learn_hands(std::int64_t frame_index)
	{
		if (frame_index % config.learning.learn_every != 0)
			return;
		const bool shared = hands.active(Side::Right) && hands.active(Side::Left) &&
				    assoc.cluster[0] >= 0 && assoc.cluster[0] == assoc.cluster[1];
		if (shared)
			return;
		// Both hands' regions extracted side by side, then learnt in turn.
		std::array<int, 2> learnt{-1, -1};
		learning_clusters.clear();
		for (Side s : kSides) {
			const int c = assoc.cluster[index(s)];
			if (!hands.active(s) || c < 0 || events[index(s)] == HandEvent::Voted)
				continue;
			if (is_hand(found[size_t(c)])) {
				learnt[size_t(index(s))] = c;
				learning_clusters.push_back(c);
			}
		}
		learner->extract(dbg.labels, found, learning_clusters);
		for (Side s : kSides)
			if (learnt[size_t(index(s))] >= 0)
				learner->learn(s, dbg.labels,
					       found[size_t(learnt[size_t(index(s))])]);
	}

	// DTL: a lost hand with a database is re-acquired on the candidate whose
	// features vote for it most (at least recover_min_votes); the hand with
	// the stronger vote chooses first. Re-acquired clusters leave the
	// candidates; a hand lost less than recover_only_frames ago is held from
	// the start rule.
	void recover(const cv::Mat &labels, const std::vector<Cluster> &cs)
	{
		learner->forget_regions();
		const LearningConfig &lc = config.learning;
		std::array<int, 2> pick{-1, -1}, pick_votes{0, 0};
		pool = candidates;
		// Largest first, equals in candidate order: an insertion sort, since
		// std::stable_sort takes a buffer from the heap and the list is short.
		for (size_t i = 1; i < pool.size(); ++i)
			for (size_t j = i;
			     j > 0 && cs[size_t(pool[j])].area > cs[size_t(pool[j - 1])].area; --j)
				std::swap(pool[j], pool[j - 1]);
		if (pool.size() > size_t(lc.max_candidates))
			pool.resize(size_t(lc.max_candidates));
		bool votes_ahead = false;
		for (Side s : kSides)
			votes_ahead |= !hands.active(s) && !learner->database(s).empty();
		if (votes_ahead)
			learner->extract(labels, cs, pool);
		for (Side s : kSides) {
			const int h = index(s);
			if (hands.active(s) || learner->database(s).empty() || pool.empty())
				continue;
			learner->vote(s, labels, cs, pool, hand_votes[h]);
			const int best = unique_best(hand_votes[h], lc.recover_min_votes);
			if (best >= 0) {
				pick[h] = best;
				pick_votes[h] = hand_votes[h][size_t(best)];
			}
		}
		if (pick[0] >= 0 && pick[0] == pick[1]) {
			// Both want it: the weaker vote takes its next best, if good enough.
			const int loser = pick_votes[0] >= pick_votes[1] ? 1 : 0;
			hand_votes[loser][size_t(pick[loser])] = 0;
			pick[loser] = unique_best(hand_votes[loser], lc.recover_min_votes);
		}
		for (Side s : kSides) {
			const int h = index(s);
			if (pick[h] < 0)
				continue;
			const int ci = pool[size_t(pick[h])];
			hands.start_on(s, cs[size_t(ci)], labels);
			events[h] = HandEvent::Reacquired;
			std::erase(candidates, ci);
		}
		for (Side s : kSides)
			hands.hold(s, !hands.active(s) && !learner->database(s).empty() &&
						      lost_for[index(s)] < lc.recover_only_frames
					      ? lc.hold_moving_fraction
					      : 0.0);
	}

	void label_and_associate(const std::optional<cv::Rect> &face_box)
	{
		cv::bitwise_and(dbg.skin, dbg.foreground, dbg.fg_skin);
		if (config.clusters.fill_skin_radius > 0) {
			// MOG2 sees a moving hand's edges better than its uniform inside;
			// a closing bounded by the skin mask fills those holes without
			// bridging to other skin across non-skin gaps.
			if (fill)
				fill->close(dbg.fg_skin, filled);
			else
				cv::morphologyEx(dbg.fg_skin, filled, cv::MORPH_CLOSE, fill_kernel);
			cv::bitwise_and(filled, dbg.skin, filled);
			cv::bitwise_or(dbg.fg_skin, filled, dbg.fg_skin);
		}
		const cv::Rect *fp = face_box ? &*face_box : nullptr;
		clusters.find(dbg.fg_skin, clusters.min_area(dbg.frame.size(), fp), dbg.labels,
			      found);
		predicted = hands.predict();
		associate(dbg.labels, found, predicted, assoc);
	}

	FrameResult process(const cv::Mat &input, bool may_defer)
	{
		finish_learning();
		defer_learning = may_defer;
		const auto start = std::chrono::steady_clock::now();
		lap_start = start;
		if (const AllocationProbe probe =
			    g_allocation_probe.load(std::memory_order_relaxed))
			lap_allocations = probe();
		FrameResult r = track(input);
		lap(Stage::Hands);
		stats.seconds += std::chrono::duration<double>(lap_start - start).count();
		++stats.frames;
		if (learner)
			stats.sift_runs = learner->sift_runs();
		stats.face_full_searches = face.full_searches();
		stats.face_local_searches = face.local_searches();
		return r;
	}

	// A frame's learn_hands() left for finish_learning() (process_deferring_learning).
	bool defer_learning = false, learning_pending = false;
	std::int64_t pending_frame = 0;

	void finish_learning()
	{
		if (!learning_pending)
			return;
		learning_pending = false;
		const auto t0 = std::chrono::steady_clock::now();
		learn_hands(pending_frame);
		const double s =
			std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
				.count();
		stats.seconds += s;
		stats.learning_seconds += s;
		stats.stage_seconds[size_t(Stage::Hands)] += s;
		stats.sift_runs = learner->sift_runs();
		++stats.deferred_learning;
	}

	std::chrono::steady_clock::time_point lap_start;
	long long lap_allocations = 0;
	// The time (and the allocations) since the last lap go to stage s.
	void lap(Stage s)
	{
		const auto now = std::chrono::steady_clock::now();
		stats.stage_seconds[size_t(s)] +=
			std::chrono::duration<double>(now - lap_start).count();
		lap_start = now;
		if (const AllocationProbe probe =
			    g_allocation_probe.load(std::memory_order_relaxed)) {
			const long long n = probe();
			stats.stage_allocations[size_t(s)] += n - lap_allocations;
			lap_allocations = n;
		}
	}

	// The same pixels either way (tests/mask_fill_test.cpp); OpenCV's drawing allocates
	// its point and edge lists on every call.
	void fill_hull(cv::Mat &mask, const std::vector<cv::Point> &hull) const
	{
		if (hull.empty())
			return;
		if (config.kernels == Kernels::Fast)
			fill_convex_polygon(mask, hull);
		else
			cv::fillConvexPoly(mask, hull, cv::Scalar(255));
	}
	void fill_scaled_ellipse(cv::Mat &mask, const Ellipse &e, double k) const
	{
		const cv::Point2d centre(e.cx, e.cy);
		const cv::Size2d axes(k * e.alpha, k * e.beta);
		const double degrees = e.theta * 180.0 / M_PI;
		if (config.kernels == Kernels::Fast)
			fill_ellipse(mask, cv::Point(centre), cv::Size(axes), degrees);
		else
			cv::ellipse(mask, centre, axes, degrees, 0, 360, cv::Scalar(255),
				    cv::FILLED);
	}

	FrameResult track(const cv::Mat &input)
	{
		FrameResult r;
		r.frame = frame++;
		double scale = 1.0;
		if (config.processing_width > 0 && input.cols != config.processing_width) {
			scale = double(config.processing_width) / input.cols;
			// The same pixels; cv::resize allocates its tables on every call. On one
			// thread: the pass is bound by memory, and waking the pool's helper cost
			// more than it saved (0.100 against 0.115 ms at 640x480, handtrack bench).
			const int k = whole_factor(input.size(), config.processing_width);
			if (config.kernels != Kernels::Fast ||
			    !area_downscale(input, k, dbg.frame, nullptr))
				cv::resize(input, dbg.frame, cv::Size(), scale, scale,
					   cv::INTER_AREA);
		} else {
			input.copyTo(dbg.frame);
		}
		const cv::Mat &bgr = dbg.frame;
		source_frame = &input;
		source_scale = scale;
		lap(Stage::Resize);
		const bool fast = config.kernels == Kernels::Fast;
		if (fast) {
			// Grey, colour bins and their histogram in one pass.
			if (!binner || binner->max_size().width < bgr.cols ||
			    binner->max_size().height < bgr.rows)
				binner = std::make_unique<ColourBinner>(
					SkinBinning::from(config.skin), bgr.size());
			bin_counts.resize(size_t(binner->binning().bin_count()));
			binner->convert(bgr, grey, bins, bin_counts);
		} else {
			cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
			cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
		}
		lap(Stage::Colour);

		const FaceDetector::Result f = face.process(bgr, grey);
		r.face_detected_this_frame = f.detected;
		lap(Stage::Face);
		if (fast) {
			if (f.detected)
				skin.learn_bins(bins, *f.face);
			skin.observe_counts(bin_counts);
			skin.segment_bins(bins, dbg.skin_prob, dbg.skin);
		} else {
			if (f.detected)
				skin.learn(hsv, *f.face);
			skin.observe_frame(hsv);
			skin.segment(hsv, dbg.skin_prob, dbg.skin);
		}
		lap(Stage::Skin);
		background.apply(bgr, dbg.foreground);
		lap(Stage::Background);
		zone.reset();
		if (f.face)
			zone = FaceZone::around(*f.face, config.background);
		const bool need_zone_mask =
			config.background.require == BackgroundConfig::Require::FaceZone ||
			config.tracking.init_from_static_skin || config.tracking.keep_previous_hull;
		if (need_zone_mask) {
			zone_mask.create(bgr.size(), CV_8U);
			fill_mask(zone_mask, 0);
			if (zone)
				zone->draw(zone_mask, config.kernels);
		}
		if (config.tracking.init_from_static_skin)
			dbg.foreground.copyTo(motion);
		if (config.tracking.init_from_static_skin || config.tracking.hand_end_of_arm)
			dbg.foreground.copyTo(raw_foreground);

		if (config.tracking.keep_previous_hull) {
			repair_mask.create(bgr.size(), CV_8U);
			fill_mask(repair_mask, 0);
			const auto pred = hands.predict();
			for (Side s : kSides) {
				fill_hull(repair_mask, hands.previous_hull(s));
				// The hull alone shrinks as MOG2 absorbs a still hand's
				// edges; the predicted ellipse, enlarged, keeps them.
				if (pred[index(s)] && config.tracking.keep_ellipse_scale > 0)
					fill_scaled_ellipse(repair_mask, *pred[index(s)],
							    config.tracking.keep_ellipse_scale);
			}
			// Not in the face zone: there the kept hull would lock the
			// hand onto the face once it passes over it.
			clear_where(repair_mask, zone_mask);
			cv::bitwise_or(dbg.foreground, repair_mask, dbg.foreground);
		}
		if (config.background.require == BackgroundConfig::Require::FaceZone)
			or_outside_zone(dbg.foreground);

		label_and_associate(f.face);

		// Stationary-hand repair: where a predicted ellipse is starved of
		// foreground, MOG2 has absorbed a still hand; restore skin as
		// foreground inside the hull of that hand's previous cluster.
		bool repair = false;
		for (Side s : kSides)
			if (hands.needs_repair(s, assoc)) {
				if (!repair) {
					repair_mask.create(bgr.size(), CV_8U);
					fill_mask(repair_mask, 0);
				}
				repair = true;
				fill_hull(repair_mask, hands.previous_hull(s));
			}
		if (repair) {
			cv::bitwise_and(dbg.skin, repair_mask, repair_mask);
			cv::bitwise_or(dbg.foreground, repair_mask, dbg.foreground);
			label_and_associate(f.face);
			r.repaired = true;
		}
		lap(Stage::Clusters);

		using Clock = std::chrono::steady_clock;
		Clock::duration learning{};
		events = {};
		if (learner) {
			const auto t0 = Clock::now();
			learner->set_frame(grey, &input, scale, r.frame);
			choose_by_votes();
			learning += Clock::now() - t0;
		}
		const FaceZone *zp = zone ? &*zone : nullptr;
		hands.update(dbg.labels, found, assoc, predicted, zp,
			     raw_foreground.empty() ? nullptr : &raw_foreground, &grey);
		if (detector)
			verify_hands(r.frame);
		if (learner) {
			// Nothing after this reads what learning changes (the databases) unless a
			// hand is to be started or re-acquired: then it runs now, else it may wait.
			if (defer_learning && !hands.wants_hand()) {
				// Only a learning frame leaves anything to do (learn_hands'
				// schedule).
				learning_pending = r.frame % config.learning.learn_every == 0;
				pending_frame = r.frame;
			} else {
				const auto t0 = Clock::now();
				learn_hands(r.frame);
				learning += Clock::now() - t0;
			}
		}
		if (hands.wants_hand()) {
			candidates.clear();
			if (config.tracking.init_from_static_skin) {
				// Skin alone outside the face zone, moving skin inside it.
				or_outside_zone(motion);
				cv::bitwise_and(dbg.skin, motion, motion);
				const cv::Rect *fp = f.face ? &*f.face : nullptr;
				clusters.find(motion, clusters.min_area(bgr.size(), fp),
					      init_labels, init_found);
				count_moving(init_labels, init_found, moving);
				for (size_t ci = 0; ci < init_found.size(); ++ci) {
					const Ellipse &e = init_found[ci].ellipse;
					const int l =
						dbg.labels.at<int>(cvRound(e.cy), cvRound(e.cx));
					bool held = false;
					for (int h = 0; h < 2; ++h)
						held |= l > 0 && assoc.cluster[h] >= 0 &&
							found[assoc.cluster[h]].label == l;
					if (!held)
						candidates.push_back(int(ci));
				}
				if (detector)
					keep_hand_candidates(init_found);
				if (learner) {
					const auto t0 = Clock::now();
					recover(init_labels, init_found);
					learning += Clock::now() - t0;
				}
				hands.initialise(init_labels, init_found, candidates, bgr.size(),
						 zp, &moving, detector ? &hand_scores : nullptr);
			} else {
				unclaimed_clusters(assoc, candidates);
				if (detector)
					keep_hand_candidates(found);
				if (learner) {
					const auto t0 = Clock::now();
					recover(dbg.labels, found);
					learning += Clock::now() - t0;
				}
				hands.initialise(dbg.labels, found, candidates, bgr.size(), zp,
						 nullptr, detector ? &hand_scores : nullptr);
			}
		}
		hands.report(assoc, r);
		for (Side s : kSides) {
			const int h = index(s);
			hands.hold(s, 0.0);
			r.hands[h].event = events[h];
			lost_for[h] = hands.active(s) ? 0 : lost_for[h] + 1;
		}
		r.clusters = int(found.size());
		r.face = f.face;

		if (scale != 1.0) {
			const double inv = 1.0 / scale;
			for (HandEstimate &h : r.hands) {
				h.ellipse.cx = (h.ellipse.cx + 0.5) * inv - 0.5;
				h.ellipse.cy = (h.ellipse.cy + 0.5) * inv - 0.5;
				h.ellipse.alpha *= inv;
				h.ellipse.beta *= inv;
			}
			if (r.face) {
				const cv::Rect &b = *r.face;
				r.face = cv::Rect(cvRound(b.x * inv), cvRound(b.y * inv),
						  cvRound(b.width * inv), cvRound(b.height * inv));
			}
		}
		stats.learning_seconds += std::chrono::duration<double>(learning).count();
		return r;
	}
};

const char *stage_name(Stage s)
{
	static const char *const names[] = {"resize",     "colour",   "face", "skin",
					    "background", "clusters", "hands"};
	static_assert(std::size(names) == size_t(Stage::Count));
	return names[size_t(s)];
}

Tracker::Tracker() = default;
Tracker::~Tracker() = default;

std::unique_ptr<Tracker> Tracker::create(const Config &config, std::string *error)
{
	std::unique_ptr<Tracker> t(new Tracker());
	t->impl_ = std::make_unique<Impl>(config);
	if (!t->impl_->face.load(error))
		return nullptr;
	if (config.mode != Mode::T) {
		t->impl_->detector =
			HandDetector::load(config.detection.model, error, config.kernels);
		if (!t->impl_->detector)
			return nullptr;
	}
	if (config.mode == Mode::DTL)
		t->impl_->learner = std::make_unique<HandLearner>(
			config.learning,
			config.reference_learning ? Kernels::Reference : config.kernels,
			&t->impl_->rows);
	return t;
}

FrameResult Tracker::process(const cv::Mat &bgr)
{
	return impl_->process(bgr, false);
}
FrameResult Tracker::process_deferring_learning(const cv::Mat &bgr)
{
	return impl_->process(bgr, true);
}
void Tracker::finish_learning()
{
	impl_->finish_learning();
}
bool Tracker::learning_pending() const
{
	return impl_->learning_pending;
}
const TrackerDebug &Tracker::debug() const
{
	return impl_->dbg;
}
const std::vector<Cluster> &Tracker::clusters() const
{
	return impl_->found;
}
const TrackerStats &Tracker::stats() const
{
	return impl_->stats;
}
const Config &Tracker::config() const
{
	return impl_->config;
}

void Tracker::reset()
{
	impl_->learning_pending = false;
	impl_->face.reset();
	impl_->skin.reset();
	impl_->background.reset();
	impl_->hands.reset();
	impl_->verify_misses = {0, 0};
	impl_->lost_for = {0, 0};
	if (impl_->learner)
		impl_->learner->reset();
	impl_->frame = 0;
}

} // namespace handtrack
