// Stage 9: the learning phase (ALGORITHM.md section 3). SIFT features of
// each hand the detector confirms go into that hand's own database; they
// vote for one cluster when a prediction meets several, and for the cluster
// that re-acquires a lost hand, so that it comes back with its identity.
// Input: the frame (grey at processing size, optionally the captured frame),
// the label image and clusters. Output: votes per candidate cluster.
// State: the two databases (fixed capacity) and this frame's extracted regions.
// Cost: one SIFT run per region asked about (about 2 ms for 128x120 pixels),
// cached within a labelling; a lookup per region against one database. With a RowPool,
// the regions one decision needs (both hands' to learn, a vote's candidates) are
// extracted side by side, one Sift per band.
#pragma once

#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"
#include "handtrack/downscale.hpp"
#include "handtrack/feature_database.hpp"
#include "handtrack/row_pool.hpp"
#include "handtrack/sift.hpp"
#include "handtrack/types.hpp"

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

namespace handtrack
{

class HandLearner
{
public:
	// kernels: Fast searches exact databases with handtrack's loop, and, when regions are
	// bounded (config.max_region > 0), extracts with handtrack's Sift, sized for that bound
	// at construction, so a frame allocates nothing; Reference uses cv::batchDistance and
	// cv::SIFT.
	// pool (may be null): extract() runs its regions on the pool's threads (Fast kernels
	// with bounded regions: each band has its own Sift, and its buffers).
	explicit HandLearner(const LearningConfig &config, Kernels kernels = Kernels::Reference,
			     RowPool *pool = nullptr);

	// The frame the following calls read. grey: at processing size. source:
	// the frame as captured (BGR) and processing pixels per source pixel, for
	// learning.source_resolution (may be null).
	void set_frame(const cv::Mat &grey, const cv::Mat *source, double source_scale,
		       std::int64_t frame);
	// The label image changed (a re-labelling): regions extracted before are stale.
	void forget_regions() { regions_used_ = 0; }

	// Extracts the features of the listed clusters' regions (indices into clusters) that
	// this labelling has not extracted yet, side by side on the pool, so that the learn()
	// and vote() calls that follow find them done. The features are the same as learn()
	// and vote() would extract one after another.
	void extract(const cv::Mat &labels, const std::vector<Cluster> &clusters,
		     const std::vector<int> &which);

	// Adds the features of cluster c's region to hand s's database, but for
	// those on another cluster's pixels (labels). Features
	// whose nearest neighbour in the other hand's database is within
	// overlap_distance are in both hands' regions: they join neither, and the
	// other's copy is removed. Returns the number added.
	int learn(Side s, const cv::Mat &labels, const Cluster &c);

	// Votes of each candidate cluster for hand s, in candidate order: its
	// region's features are matched against s's database; a match is kept if
	// its distance is below twice the smallest distance over all candidates
	// (and within max_match_distance, when set); a kept match on a pixel of
	// the cluster gives 2 votes, one elsewhere in its region 1. All zero when
	// the database is empty.
	void vote(Side s, const cv::Mat &labels, const std::vector<Cluster> &clusters,
		  const std::vector<int> &candidates, std::vector<int> &votes);

	const FeatureDatabase &database(Side s) const { return databases_[size_t(index(s))]; }
	void reset();

	std::int64_t sift_runs() const { return sift_runs_; }

	// The region SIFT looks at: the box grown by box_enlarge of its size,
	// about its centre, within the frame.
	static cv::Rect region(const cv::Rect &box, double enlarge, const cv::Size &frame);

private:
	struct Features {
		int label = 0;
		cv::Rect box;
		std::vector<cv::Point> at; // keypoints, processing pixels
		cv::Mat descriptors;       // one row per keypoint (with Sift, rows of storage)
		cv::Mat storage;           // Sift's capacity of rows, allocated once
	};
	// What one thread needs to extract a region: its SIFT and the crops it reads.
	struct Extractor {
		std::unique_ptr<Sift> sift; // the fast kernels with bounded regions
		cv::Mat crop_grey, crop_scaled, crop_buffer;
		AreaResize area_resize;
		std::vector<cv::KeyPoint> keypoints;
	};
	// The features of cluster c's region, extracted once per labelling.
	const Features &features(const cv::Mat &labels, const Cluster &c);
	// The index in regions_ of cluster c's entry, or -1.
	long cached(const Cluster &c) const;
	// The index of a new entry for cluster c, its features not yet extracted.
	size_t claim(const Cluster &c);
	// Fills f (claimed for its cluster) with the features of its region, using e's buffers;
	// counts a SIFT run when the region was large enough for one.
	void fill(Features &f, const cv::Mat &labels, Extractor &e);

	// e.crop_grey := bgr in grey (with the fast kernels, a view of e.crop_buffer).
	void grey_crop(const cv::Mat &bgr, Extractor &e) const;

	LearningConfig config_;
	Kernels kernels_;
	std::array<FeatureDatabase, 2> databases_;
	cv::Ptr<cv::SIFT> sift_;
	RowPool *pool_;
	std::vector<Extractor> extractors_; // one per pool band (at least one)
	cv::Size reserved_;                 // the frame size their crop buffers hold
	bool own_sift_ = false;             // extractors_ have a Sift each
	std::vector<Features> regions_;
	size_t regions_used_ = 0;
	cv::Mat grey_;
	const cv::Mat *source_ = nullptr;
	double source_scale_ = 1.0;
	std::int64_t frame_ = 0;
	std::atomic<std::int64_t> sift_runs_{0}; // counted by extract()'s bands
	std::vector<size_t> pending_;            // extract()'s entries (in regions_) still to fill
	std::vector<FeatureMatch> matches_;
	std::vector<char> keep_;
	std::vector<int> drop_;
	std::vector<std::vector<FeatureMatch>> candidate_matches_;
};

} // namespace handtrack
