#include "handtrack/feature_database.hpp"

#include <opencv2/flann.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace handtrack
{

namespace
{

// Candidates asked of the index per query: the nearest may be stale (its
// slot rewritten since the build), so a few are taken and the first valid one kept.
constexpr int kIndexCandidates = 4;

} // namespace

FeatureDatabase::FeatureDatabase(int capacity, int trees, int checks, double rebuild_fraction)
    : rows_(std::max(capacity, 1), kDescriptorSize, CV_32F, cv::Scalar(0)),
      used_(size_t(std::max(capacity, 1)), 0), live_(used_.size(), 0), trees_(trees),
      checks_(checks), rebuild_fraction_(rebuild_fraction), packed_(rows_.size(), CV_32F),
      packed_slot_(used_.size(), -1), slot_packed_(used_.size(), -1),
      packed_stale_(used_.size(), 0), is_staged_(used_.size(), 0)
{
	if (capacity < 1)
		throw std::invalid_argument("feature database capacity must be at least 1");
	staged_.reserve(used_.size()); // each slot is staged at most once
}

FeatureDatabase::~FeatureDatabase() = default;
FeatureDatabase::FeatureDatabase(FeatureDatabase &&) noexcept = default;
FeatureDatabase &FeatureDatabase::operator=(FeatureDatabase &&) noexcept = default;

int FeatureDatabase::free_slot() const
{
	for (size_t i = 0; i < live_.size(); ++i)
		if (!live_[i])
			return int(i);
	// Full: the least recently used, lowest slot first.
	size_t victim = 0;
	for (size_t i = 1; i < used_.size(); ++i)
		if (used_[i] < used_[victim])
			victim = i;
	return int(victim);
}

void FeatureDatabase::changed(int slot)
{
	const int p = slot_packed_[size_t(slot)];
	if (p >= 0 && !packed_stale_[size_t(p)]) {
		packed_stale_[size_t(p)] = 1;
		++stale_;
	}
	if (!is_staged_[size_t(slot)]) {
		is_staged_[size_t(slot)] = 1;
		staged_.push_back(slot);
	}
}

void FeatureDatabase::add(const cv::Mat &descriptors, const std::vector<char> *keep,
			  std::int64_t now)
{
	if (descriptors.empty())
		return;
	CV_Assert(descriptors.type() == CV_32F && descriptors.cols == kDescriptorSize);
	for (int r = 0; r < descriptors.rows; ++r) {
		if (keep && !(*keep)[size_t(r)])
			continue;
		const int slot = free_slot();
		if (!live_[size_t(slot)]) {
			live_[size_t(slot)] = 1;
			++size_;
		}
		descriptors.row(r).copyTo(rows_.row(slot));
		used_[size_t(slot)] = now;
		changed(slot);
	}
}

void FeatureDatabase::remove(int entry)
{
	if (!live_[size_t(entry)])
		return;
	live_[size_t(entry)] = 0;
	used_[size_t(entry)] = 0;
	--size_;
	changed(entry);
}

void FeatureDatabase::clear()
{
	for (int slot = 0; slot < capacity(); ++slot)
		if (live_[size_t(slot)])
			remove(slot);
}

void FeatureDatabase::rebuild()
{
	packed_rows_ = 0;
	std::fill(slot_packed_.begin(), slot_packed_.end(), -1);
	for (size_t i = 0; i < live_.size(); ++i)
		if (live_[i]) {
			rows_.row(int(i)).copyTo(packed_.row(packed_rows_));
			slot_packed_[i] = packed_rows_;
			packed_slot_[size_t(packed_rows_++)] = int(i);
		}
	std::fill(packed_stale_.begin(), packed_stale_.end(), 0);
	stale_ = 0;
	for (int slot : staged_)
		is_staged_[size_t(slot)] = 0;
	staged_.clear();
	// FLANN draws its random split dimensions from OpenCV's thread-local RNG;
	// a fixed seed makes the trees, and so the matches, the same run after
	// run, and restoring the RNG leaves the caller's sequence untouched.
	cv::RNG &rng = cv::theRNG();
	const cv::RNG saved = rng;
	rng = cv::RNG(0x5eed);
	index_ = std::make_unique<cv::flann::Index>(packed_.rowRange(0, packed_rows_),
						    cv::flann::KDTreeIndexParams(trees_),
						    cvflann::FLANN_DIST_L2);
	rng = saved;
	++rebuilds_;
}

float FeatureDatabase::distance_squared(const float *query, int slot) const
{
	const float *row = rows_.ptr<float>(slot);
	float s = 0.0f;
	for (int i = 0; i < kDescriptorSize; ++i) {
		const float d = query[i] - row[i];
		s += d * d;
	}
	return s;
}

void FeatureDatabase::nearest(const cv::Mat &queries, std::vector<FeatureMatch> &out)
{
	out.clear();
	if (queries.empty())
		return;
	CV_Assert(queries.type() == CV_32F && queries.cols == kDescriptorSize);
	if (size_ == 0) {
		for (int q = 0; q < queries.rows; ++q)
			out.push_back({q, -1, 0.0f});
		return;
	}
	const double limit = rebuild_fraction_ * std::max(packed_rows_, 1);
	if (!index_ || packed_rows_ == 0 || double(staged_.size()) > limit || stale_ > limit)
		rebuild();
	const int k = std::min(kIndexCandidates, packed_rows_);
	index_->knnSearch(queries, found_index_, found_distance_, k,
			  cv::flann::SearchParams(checks_));
	for (int q = 0; q < queries.rows; ++q) {
		int best = -1;
		float best_d2 = std::numeric_limits<float>::infinity();
		for (int j = 0; j < k; ++j) {
			const int p = found_index_.at<int>(q, j);
			if (p >= 0 && !packed_stale_[size_t(p)]) {
				best = packed_slot_[size_t(p)];
				best_d2 = found_distance_.at<float>(q, j); // FLANN's L2 is squared
				break;
			}
		}
		// What went in since the build: by brute force.
		const float *query = queries.ptr<float>(q);
		for (int slot : staged_) {
			if (!live_[size_t(slot)])
				continue;
			const float d2 = distance_squared(query, slot);
			if (d2 < best_d2) {
				best_d2 = d2;
				best = slot;
			}
		}
		if (best < 0) // every candidate the index gave is stale: all live rows, then
			for (int slot = 0; slot < capacity(); ++slot)
				if (live_[size_t(slot)]) {
					const float d2 = distance_squared(query, slot);
					if (d2 < best_d2) {
						best_d2 = d2;
						best = slot;
					}
				}
		out.push_back({q, best, std::sqrt(std::max(0.0f, best_d2))});
	}
}

} // namespace handtrack
