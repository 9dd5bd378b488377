#include "handtrack/hand_tracker.hpp"

#include "handtrack/convex_hull.hpp"
#include "handtrack/template_match.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace handtrack
{

HandTracker::HandTracker(const TrackingConfig &config, Kernels kernels)
    : config_(config), kernels_(kernels)
{
	usable_.reserve(64);
}

void HandTracker::reset()
{
	hands_ = {};
}

void HandTracker::lose(Side s)
{
	Hand &h = hands_[index(s)];
	h.active = false;
	h.missed = 0;
	h.history = 0;
	h.hull.clear();
}

std::array<std::optional<Ellipse>, 2> HandTracker::predict() const
{
	std::array<std::optional<Ellipse>, 2> out;
	for (int i = 0; i < 2; ++i) {
		const Hand &h = hands_[i];
		if (!h.active)
			continue;
		Ellipse e = h.ellipse;
		if (config_.predict && h.history >= 2) {
			// C(t) = C(t-1) + k (C(t-1) - C(t-2)); k = 1 is the thesis' 2C(t-1) -
			// C(t-2).
			e.cx = h.prev[0].x + config_.velocity_damping * (h.prev[0].x - h.prev[1].x);
			e.cy = h.prev[0].y + config_.velocity_damping * (h.prev[0].y - h.prev[1].y);
		}
		out[i] = e;
	}
	return out;
}

bool HandTracker::needs_repair(Side s, const Association &a) const
{
	const Hand &h = hands_[index(s)];
	if (!config_.stationary_repair || !h.active || h.hull.empty())
		return false;
	const double area = M_PI * h.ellipse.alpha * h.ellipse.beta;
	return a.inside[index(s)] < config_.repair_fraction * area;
}

void HandTracker::cluster_hull(const Cluster &c, const cv::Mat &labels,
			       std::vector<cv::Point> &hull)
{
	// The hull of a set equals the hull of its row extremes: at most two points a row, so
	// room for two a row of the frame, taken once, keeps the vectors from growing later.
	const size_t most = 2 * size_t(labels.rows);
	if (scratch_.capacity() < most)
		scratch_.reserve(most);
	if (hull.capacity() < most)
		hull.reserve(most);
	if (hull_work_.capacity() < 2 * most)
		hull_work_.reserve(2 * most);
	scratch_.clear();
	for (int y = c.box.y; y < c.box.y + c.box.height; ++y) {
		const int *l = labels.ptr<int>(y);
		int first = -1, last = -1;
		for (int x = c.box.x; x < c.box.x + c.box.width; ++x) {
			if (l[x] == c.label) {
				if (first < 0)
					first = x;
				last = x;
			}
		}
		if (first >= 0) {
			scratch_.emplace_back(first, y);
			if (last != first)
				scratch_.emplace_back(last, y);
		}
	}
	// cv::convexHull takes its work buffers from the heap past about 130 points.
	if (kernels_ == Kernels::Fast && convex_hull_of_rows(scratch_, hull, hull_work_))
		return;
	hull.clear();
	if (!scratch_.empty())
		cv::convexHull(scratch_, hull);
}

void HandTracker::start(Hand &h, const Ellipse &e, const Cluster &c, const cv::Mat &labels)
{
	h.active = true;
	h.ever = true;
	h.ellipse = e;
	h.reported = e;
	h.prev[0] = {e.cx, e.cy};
	h.prev[1] = h.prev[0];
	h.history = 1;
	h.missed = 0;
	h.started_now = true;
	cluster_hull(c, labels, h.hull);
}

void HandTracker::start_on(Side s, const Cluster &c, const cv::Mat &labels)
{
	start(hands_[index(s)], c.ellipse, c, labels);
}

void HandTracker::take(Hand &h, const Ellipse &e, const Cluster &c, const cv::Mat &labels)
{
	h.ellipse = e;
	h.reported = e;
	h.prev[1] = h.prev[0];
	h.prev[0] = {e.cx, e.cy};
	++h.history;
	h.missed = 0;
	cluster_hull(c, labels, h.hull);
}

std::array<int, 2> HandTracker::initial_assignment(const std::vector<Cluster> &clusters,
						   const std::vector<int> &candidates,
						   const std::array<bool, 2> &wanted,
						   const cv::Size &frame)
{
	std::array<int, 2> pick{-1, -1};
	const cv::Point2d corner[2] = {{0.0, double(frame.height)},
				       {double(frame.width), double(frame.height)}};
	auto dist = [&](int ci, int h) {
		const Ellipse &e = clusters[ci].ellipse;
		return std::hypot(e.cx - corner[h].x, e.cy - corner[h].y);
	};
	// Nearest candidate to each wanted corner; if both want the same one, it
	// goes to the nearer corner and the other hand takes its next best.
	for (int h = 0; h < 2; ++h) {
		if (!wanted[h])
			continue;
		double best = std::numeric_limits<double>::infinity();
		for (int ci : candidates)
			if (dist(ci, h) < best) {
				best = dist(ci, h);
				pick[h] = ci;
			}
	}
	if (wanted[0] && wanted[1] && pick[0] >= 0 && pick[0] == pick[1]) {
		const int shared = pick[0];
		const int loser = dist(shared, 0) <= dist(shared, 1) ? 1 : 0;
		pick[loser] = -1;
		double best = std::numeric_limits<double>::infinity();
		for (int ci : candidates)
			if (ci != shared && dist(ci, loser) < best) {
				best = dist(ci, loser);
				pick[loser] = ci;
			}
	}
	return pick;
}

void HandTracker::start_by_face_sides(const cv::Mat &labels, const std::vector<Cluster> &clusters,
				      const std::vector<int> &candidates, const cv::Size &frame,
				      const FaceZone *face, const std::vector<int> *moving,
				      const std::vector<float> *hand_scores)
{
	std::vector<int> &usable = usable_;
	usable.clear();
	for (int ci : candidates) {
		const Ellipse &e = clusters[ci].ellipse;
		if (face) {
			if (face->contains(e.cx, e.cy))
				continue;
			// face->face holds the zone's half axes; the face box is smaller.
			const double fw = 2.0 * face->face.alpha, fh = 2.0 * face->face.beta;
			if (config_.init_max_side_widths > 0 &&
			    std::abs(e.cx - face->face.cx) > config_.init_max_side_widths * fw)
				continue;
			if (config_.init_max_above > 0 &&
			    face->face.cy - e.cy > config_.init_max_above * fh)
				continue;
		}
		usable.push_back(ci);
	}
	const bool want[2] = {!hands_[0].active && (hands_[0].held == 0.0 || moving),
			      !hands_[1].active && (hands_[1].held == 0.0 || moving)};
	const double mid = face ? face->face.cx : frame.width / 2.0;

	if (want[0] && want[1] && usable.size() == 1 && face && hands_[0].held == 0.0 &&
	    hands_[1].held == 0.0) {
		const Cluster &c = clusters[usable[0]];
		const double face_area = face->box.area();
		const bool central = std::abs(c.ellipse.cx - face->face.cx) <
				     config_.init_split_midline_widths * face->box.width;
		if (c.area > config_.init_split_face_fraction * face_area || central) {
			// Both hands in one cluster (clasped, touching): split it at its
			// centre; the image-left half is the RIGHT hand.
			PixelMoments half[2];
			for (int y = c.box.y; y < c.box.y + c.box.height; ++y) {
				const int *l = labels.ptr<int>(y);
				for (int x = c.box.x; x < c.box.x + c.box.width; ++x)
					if (l[x] == c.label)
						half[x < c.ellipse.cx ? 0 : 1].add(x, y);
			}
			for (int i = 0; i < 2; ++i) {
				Ellipse e;
				if (ellipse_from_moments(half[i], config_.ellipse_scale, e))
					start(hands_[i], e, c, labels);
			}
			return;
		}
	}
	// Otherwise each wanted hand takes the best usable cluster on its side of
	// the face: moving pixels count fully, still ones at init_still_weight
	// (hands move; necklines and skin-coloured walls do not).
	// With a detector, a cluster it calls a hand weighs init_hand_boost times
	// more: detection first, the side rule's preferences after it.
	auto score = [&](int ci) {
		const double m = moving ? (*moving)[ci] : 0.0;
		const double w = hand_scores && (*hand_scores)[ci] >= config_.init_hand_threshold
					 ? config_.init_hand_boost
					 : 1.0;
		return w * (m + config_.init_still_weight * (clusters[ci].area - m));
	};
	int used = -1;
	for (int i = 0; i < 2; ++i) {
		if (!want[i])
			continue;
		int best = -1;
		for (int ci : usable) {
			if (ci == used)
				continue;
			if (hands_[i].held > 0.0 &&
			    (*moving)[ci] < hands_[i].held * clusters[ci].area)
				continue;
			const bool on_side = i == 0 ? clusters[ci].ellipse.cx < mid
						    : clusters[ci].ellipse.cx >= mid;
			if (on_side && (best < 0 || score(ci) > score(best)))
				best = ci;
		}
		if (best >= 0) {
			start(hands_[i], clusters[best].ellipse, clusters[best], labels);
			used = best;
		}
	}
}

bool HandTracker::hand_end(int i, const Cluster &c, const cv::Mat &labels, const Ellipse &all,
			   const std::array<std::optional<Ellipse>, 2> &predicted, bool shared,
			   const FaceZone &face, const cv::Mat *motion, Ellipse &out) const
{
	const double sigma = all.alpha / config_.ellipse_scale;
	const double length = std::sqrt(12.0) * sigma; // of a uniform bar with this variance
	const double hand = config_.hand_length * face.box.height;
	if (length <= config_.hand_end_min_lengths * hand)
		return false;
	// A cluster that has swallowed the face has the face at its upper end.
	const cv::Point face_centre(int(face.face.cx), int(face.face.cy));
	if (c.box.contains(face_centre) && labels.at<int>(face_centre.y, face_centre.x) == c.label)
		return false;
	const double ct = std::cos(all.theta), st = std::sin(all.theta);
	std::optional<EllipseDistance> mine, theirs;
	if (shared && predicted[i] && predicted[1 - i]) {
		mine.emplace(*predicted[i]);
		theirs.emplace(*predicted[1 - i]);
	}
	// Pass 0 finds the extent along the major axis; pass 1 gathers the
	// pixels within a hand's length of either end, and how many of them move.
	double tmin = 1e300, tmax = -1e300;
	PixelMoments end[2]; // [0]: the -axis end, [1]: the +axis end
	int moving[2] = {0, 0};
	for (int pass = 0; pass < 2; ++pass) {
		for (int y = c.box.y; y < c.box.y + c.box.height; ++y) {
			const int *l = labels.ptr<int>(y);
			const uchar *f = motion ? motion->ptr<uchar>(y) : nullptr;
			for (int x = c.box.x; x < c.box.x + c.box.width; ++x) {
				if (l[x] != c.label)
					continue;
				if (mine && mine->squared(x, y) > theirs->squared(x, y))
					continue;
				const double t = (x - all.cx) * ct + (y - all.cy) * st;
				if (pass == 0) {
					tmin = std::min(tmin, t);
					tmax = std::max(tmax, t);
					continue;
				}
				for (int e = 0; e < 2; ++e)
					if (e ? t >= tmax - hand : t <= tmin + hand) {
						end[e].add(x, y);
						moving[e] += f && f[x];
					}
			}
		}
	}
	// The distal end is the one that moves: hands move, elbows hardly do.
	// When neither clearly moves: the upper end of a steep cluster, the end
	// nearer the body's midline of a flat one.
	int distal;
	const double lo = std::min(moving[0], moving[1]), hi = std::max(moving[0], moving[1]);
	if (motion && hi >= config_.hand_end_motion_pixels &&
	    hi > config_.hand_end_motion_ratio * lo)
		distal = moving[1] > moving[0] ? 1 : 0;
	else if (std::abs(st) > 0.5)
		distal = st > 0 ? 0 : 1; // smaller y
	else
		distal = std::abs(all.cx + ct * tmax - face.face.cx) <
					 std::abs(all.cx + ct * tmin - face.face.cx)
				 ? 1
				 : 0;
	return end[distal].n >= 1 && ellipse_from_moments(end[distal], config_.ellipse_scale, out);
}

void HandTracker::keep_template(Hand &h, const cv::Mat &grey)
{
	const double r = std::max(h.ellipse.alpha, h.ellipse.beta);
	const cv::Rect box = cv::Rect(cvRound(h.ellipse.cx - r), cvRound(h.ellipse.cy - r),
				      cvRound(2 * r) + 1, cvRound(2 * r) + 1) &
			     cv::Rect(0, 0, grey.cols, grey.rows);
	if (box.width < 4 || box.height < 4) {
		h.templ.release();
		return;
	}
	// A view of a frame-sized buffer made once: copyTo into a view of the right size
	// does not reallocate as the hand's size changes.
	if (h.templ_store.cols < grey.cols || h.templ_store.rows < grey.rows) {
		h.templ_store.create(grey.size(), CV_8U);
		matcher_.reserve(grey.size()); // no window is larger than the frame
	}
	h.templ = h.templ_store(cv::Rect(0, 0, box.width, box.height));
	grey(box).copyTo(h.templ);
	h.centre_in_templ = {h.ellipse.cx - box.x, h.ellipse.cy - box.y};
}

bool HandTracker::match_template(Hand &h, const Ellipse &predicted, const cv::Mat &grey,
				 cv::Point2d &centre)
{
	if (h.templ.empty())
		return false;
	const int tw = h.templ.cols, th = h.templ.rows;
	const int margin = std::max(tw, th) / 2;
	const cv::Rect window = cv::Rect(cvRound(predicted.cx - h.centre_in_templ.x) - margin,
					 cvRound(predicted.cy - h.centre_in_templ.y) - margin,
					 tw + 2 * margin, th + 2 * margin) &
				cv::Rect(0, 0, grey.cols, grey.rows);
	if (window.width < tw || window.height < th)
		return false;
	double best;
	cv::Point at;
	if (kernels_ == Kernels::Fast) {
		TemplateMatch m;
		matcher_.best(grey(window), h.templ, m);
		best = m.score;
		at = m.at;
	} else {
		cv::matchTemplate(grey(window), h.templ, match_scores_, cv::TM_CCOEFF_NORMED);
		cv::minMaxLoc(match_scores_, nullptr, &best, nullptr, &at);
	}
	if (!(best >= config_.merge_template_score))
		return false;
	centre = {window.x + at.x + h.centre_in_templ.x, window.y + at.y + h.centre_in_templ.y};
	return true;
}

void HandTracker::update(const cv::Mat &labels, const std::vector<Cluster> &clusters,
			 const Association &a,
			 const std::array<std::optional<Ellipse>, 2> &predicted,
			 const FaceZone *face, const cv::Mat *motion, const cv::Mat *grey)
{
	for (Hand &h : hands_)
		h.started_now = false;
	for (int i = 0; i < 2; ++i) {
		Hand &h = hands_[i];
		if (!h.active)
			continue;
		const int ci = a.cluster[i];
		Ellipse e;
		if (ci >= 0 && ellipse_from_moments(a.assigned[i], config_.ellipse_scale, e)) {
			const bool merged = hands_[1 - i].active && a.cluster[1 - i] == ci;
			cv::Point2d matched;
			if (merged && grey && predicted[i] && config_.merge_template_score > 0 &&
			    match_template(h, *predicted[i], *grey, matched)) {
				// The hand's own appearance finds it inside the merged blob.
				e = h.ellipse;
				e.cx = matched.x;
				e.cy = matched.y;
				take(h, e, clusters[ci], labels);
				continue;
			}
			if (merged && config_.merge_momentum > 0 && predicted[i]) {
				// In a merged cluster the assigned pixels pull both hands to
				// its centre and their velocities cancel; trust the motion
				// from before the merge instead, and keep the hand's shape.
				const double k = config_.merge_momentum;
				const cv::Rect &b = clusters[ci].box;
				e.cx = std::clamp(k * predicted[i]->cx + (1 - k) * e.cx,
						  double(b.x), double(b.x + b.width - 1));
				e.cy = std::clamp(k * predicted[i]->cy + (1 - k) * e.cy,
						  double(b.y), double(b.y + b.height - 1));
				e.alpha = h.ellipse.alpha;
				e.beta = h.ellipse.beta;
				e.theta = h.ellipse.theta;
			}
			take(h, e, clusters[ci], labels);
			if (!merged && grey && config_.merge_template_score > 0)
				keep_template(h, *grey);
			// The hypothesis keeps the whole cluster part (a steadier
			// prediction); the reported hand is its distal end.
			if (config_.hand_end_of_arm && face)
				hand_end(i, clusters[ci], labels, e, predicted,
					 a.cluster[1 - i] == ci, *face, motion, h.reported);
		} else if (++h.missed >= config_.lost_after_frames) {
			h.active = false;
			h.history = 0;
			h.hull.clear();
		}
	}
}

void HandTracker::initialise(const cv::Mat &labels, const std::vector<Cluster> &clusters,
			     const std::vector<int> &candidates, const cv::Size &frame,
			     const FaceZone *face, const std::vector<int> *moving,
			     const std::vector<float> *hand_scores)
{
	if (!wants_hand())
		return;
	if (config_.init == TrackingConfig::Init::FaceSides) {
		start_by_face_sides(labels, clusters, candidates, frame, face, moving, hand_scores);
		return;
	}
	const std::array<bool, 2> wanted{!hands_[0].active && hands_[0].held == 0.0,
					 !hands_[1].active && hands_[1].held == 0.0};
	const auto pick = initial_assignment(clusters, candidates, wanted, frame);
	for (int i = 0; i < 2; ++i)
		if (wanted[i] && pick[i] >= 0)
			start(hands_[i], clusters[pick[i]].ellipse, clusters[pick[i]], labels);
}

void HandTracker::report(const Association &a, FrameResult &out) const
{
	for (int i = 0; i < 2; ++i) {
		const Hand &h = hands_[i];
		HandEstimate &est = out.hands[i];
		est.has_position = h.ever;
		est.ellipse = h.reported;
		if (!h.active || h.missed > 0) {
			est.state = HandState::Lost;
			est.confidence = 0.0;
			est.pixels = 0;
			continue;
		}
		const bool shared = hands_[1 - i].active && a.cluster[i] >= 0 &&
				    a.cluster[i] == a.cluster[1 - i];
		est.state = shared ? HandState::Occluded : HandState::Tracked;
		// A hand (re)started this frame took no pixels from the association, even
		// when one was made for a hypothesis it dropped.
		est.pixels = int(a.cluster[i] >= 0 && !h.started_now ? a.assigned[i].n : 0);
		const double area = M_PI * h.ellipse.alpha * h.ellipse.beta;
		est.confidence = area > 0 ? std::min(1.0, est.pixels / area) : 0.0;
		if (est.pixels == 0) // just (re)started from a cluster
			est.confidence = 0.5;
	}
}

} // namespace handtrack
