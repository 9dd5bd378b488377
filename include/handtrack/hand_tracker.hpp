// Stage 7: the two hand hypotheses over time: initialisation, constant-
// velocity prediction, update from the association, loss.
// Input: clusters and their association. Output: the per-hand estimates.
// State: each hand's ellipse, its last two centres, its last cluster's hull.
#pragma once

#include "handtrack/association.hpp"
#include "handtrack/config.hpp"
#include "handtrack/face_zone.hpp"
#include "handtrack/template_match.hpp"

#include <array>
#include <optional>
#include <vector>

namespace handtrack
{

class HandTracker
{
public:
	// kernels: Fast matches templates with handtrack/template_match (no heap), Reference
	// with cv::matchTemplate.
	explicit HandTracker(const TrackingConfig &config, Kernels kernels = Kernels::Reference);

	// The ellipses to associate against this frame (prediction applied).
	std::array<std::optional<Ellipse>, 2> predict() const;
	// True when the hand's predicted ellipse holds fewer foreground-skin
	// pixels than repair_fraction x its area.
	bool needs_repair(Side s, const Association &a) const;
	// The convex hull of the hand's cluster in the previous frame (empty if none).
	const std::vector<cv::Point> &previous_hull(Side s) const { return hands_[index(s)].hull; }

	// Applies the association to the active hands; a hand left without a
	// cluster for lost_after_frames frames loses its hypothesis.
	// predicted: what predict() returned for this frame; face: the face zone;
	// motion: the raw foreground mask (255 = moving), if known; grey: the
	// frame, for the appearance templates that carry hands through a merge.
	void update(const cv::Mat &labels, const std::vector<Cluster> &clusters,
		    const Association &a, const std::array<std::optional<Ellipse>, 2> &predicted,
		    const FaceZone *face, const cv::Mat *motion = nullptr,
		    const cv::Mat *grey = nullptr);
	// True when a hand has no hypothesis and should be (re)started.
	bool wants_hand() const { return !hands_[0].active || !hands_[1].active; }
	// Starts hands without a hypothesis from the candidate clusters, by the
	// configured rule. face: the face zone this frame, if a face is known.
	// moving: per cluster, its pixels in the raw foreground (may be null).
	// hand_scores: per cluster, the detector's hand score (DT; may be null):
	// the FaceSides rule then weighs each candidate by it.
	void initialise(const cv::Mat &labels, const std::vector<Cluster> &clusters,
			const std::vector<int> &candidates, const cv::Size &frame,
			const FaceZone *face, const std::vector<int> *moving = nullptr,
			const std::vector<float> *hand_scores = nullptr);
	// The per-hand estimates after this frame's update and initialise.
	void report(const Association &a, FrameResult &out) const;
	void reset();
	// Drops a hand's hypothesis (the detector called its cluster no hand); it
	// reports its last position as lost until a candidate restarts it.
	void lose(Side s);
	bool active(Side s) const { return hands_[index(s)].active; }
	// Starts hand s on cluster c: the learning phase's re-acquisition.
	void start_on(Side s, const Cluster &c, const cv::Mat &labels);
	// While its feature database may still find it, a held hand is started by
	// initialise() only on a candidate of which at least this fraction of
	// pixels moves (FaceSides with motion known; never otherwise), so that a
	// still skin-coloured object cannot take its identity. 0 = not held.
	void hold(Side s, double min_moving_fraction)
	{
		hands_[index(s)].held = min_moving_fraction;
	}

	// The thesis' initial rule: the cluster nearest the image's bottom-left
	// corner is RIGHT, the one nearest the bottom-right is LEFT. Returns the
	// chosen cluster index per hand (-1 = none) among the candidates.
	static std::array<int, 2> initial_assignment(const std::vector<Cluster> &clusters,
						     const std::vector<int> &candidates,
						     const std::array<bool, 2> &wanted,
						     const cv::Size &frame);

private:
	struct Hand {
		bool active = false;
		Ellipse ellipse;     // the hypothesis
		Ellipse reported;    // what is reported: the hand end of the hypothesis' pixels
		cv::Point2d prev[2]; // centres at t-1 and t-2
		int history = 0;     // centres known (0, 1, 2+)
		int missed = 0;
		bool started_now = false; // by initialise, since the last update
		std::vector<cv::Point> hull;
		bool ever = false;
		double held = 0.0;
		cv::Mat templ;       // grey patch of the hand, last seen on its own
		cv::Mat templ_store; // the buffer templ views
		cv::Point2d centre_in_templ;
	};
	// Where hand h's template matches best near its prediction, if well enough.
	bool match_template(Hand &h, const Ellipse &predicted, const cv::Mat &grey,
			    cv::Point2d &centre);
	void keep_template(Hand &h, const cv::Mat &grey);
	cv::Mat match_scores_;
	TemplateMatcher matcher_;
	// The hand end of the pixels of cluster c that go to hand i.
	bool hand_end(int i, const Cluster &c, const cv::Mat &labels, const Ellipse &all,
		      const std::array<std::optional<Ellipse>, 2> &predicted, bool shared,
		      const FaceZone &face, const cv::Mat *motion, Ellipse &out) const;
	void start(Hand &h, const Ellipse &e, const Cluster &c, const cv::Mat &labels);
	// The FaceSides rule; fills ellipses for the hands it starts.
	void start_by_face_sides(const cv::Mat &labels, const std::vector<Cluster> &clusters,
				 const std::vector<int> &candidates, const cv::Size &frame,
				 const FaceZone *face, const std::vector<int> *moving,
				 const std::vector<float> *hand_scores);
	void take(Hand &h, const Ellipse &e, const Cluster &c, const cv::Mat &labels);
	void cluster_hull(const Cluster &c, const cv::Mat &labels, std::vector<cv::Point> &hull);

	TrackingConfig config_;
	Kernels kernels_;
	std::array<Hand, 2> hands_;
	std::vector<cv::Point> scratch_;
	std::vector<int> hull_work_;
	std::vector<int> usable_; // start_by_face_sides(): the candidates it may start from
};

} // namespace handtrack
