#include "handtrack/feature_database.hpp"

#include "simd/avx2_clones.hpp"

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

// Exact search's distance: eight partial sums, lane j over elements j, j + 8, ..., so the
// compiler keeps them in vector registers and the result does not depend on its vector width
// (SSE2's two registers or AVX2's one: the same sums, without fused multiply-adds).
inline float squared_l2(const float *a, const float *b)
{
	float lane[8] = {};
	for (int i = 0; i < FeatureDatabase::kDescriptorSize; i += 8)
		for (int j = 0; j < 8; ++j) {
			const float d = a[i + j] - b[i + j];
			lane[j] += d * d;
		}
	return ((lane[0] + lane[4]) + (lane[1] + lane[5])) +
	       ((lane[2] + lane[6]) + (lane[3] + lane[7]));
}

// The nearest live row to query (a tie goes to the lowest row), -1 if none; *d2 its
// squared distance. Built for AVX2 too (src/simd/avx2_clones.hpp).
HANDTRACK_AVX2_CLONES int nearest_row(const float *query, const float *rows, const char *live,
				      int count, float *d2)
{
	int best = -1;
	float best_d2 = std::numeric_limits<float>::infinity();
	for (int r = 0; r < count; ++r) {
		if (!live[r])
			continue;
		const float d =
			squared_l2(query, rows + size_t(r) * FeatureDatabase::kDescriptorSize);
		if (d < best_d2) {
			best_d2 = d;
			best = r;
		}
	}
	*d2 = best_d2;
	return best;
}

} // namespace

FeatureDatabase::FeatureDatabase(int capacity, int trees, int checks, double rebuild_fraction,
				 Kernels kernels)
    : rows_(std::max(capacity, 1), kDescriptorSize, CV_32F, cv::Scalar(0)),
      used_(size_t(std::max(capacity, 1)), 0), live_(used_.size(), 0), trees_(trees),
      checks_(checks), rebuild_fraction_(rebuild_fraction), kernels_(kernels),
      packed_(rows_.size(), CV_32F), packed_slot_(used_.size(), -1), slot_packed_(used_.size(), -1),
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

void FeatureDatabase::pack_live_rows()
{
	packed_rows_ = 0;
	std::fill(slot_packed_.begin(), slot_packed_.end(), -1);
	for (size_t i = 0; i < live_.size(); ++i)
		if (live_[i]) {
			rows_.row(int(i)).copyTo(packed_.row(packed_rows_));
			slot_packed_[i] = packed_rows_;
			packed_slot_[size_t(packed_rows_++)] = int(i);
		}
}

void FeatureDatabase::rebuild()
{
	pack_live_rows();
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
	if (trees_ == 0) {
		nearest_exact(queries, out);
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

void FeatureDatabase::nearest_exact(const cv::Mat &queries, std::vector<FeatureMatch> &out)
{
	if (kernels_ == Kernels::Reference) {
		pack_live_rows();
		cv::batchDistance(queries, packed_.rowRange(0, packed_rows_), found_distance_,
				  CV_32F, found_index_, cv::NORM_L2SQR, 1);
		for (int q = 0; q < queries.rows; ++q) {
			const int p = found_index_.at<int>(q, 0);
			const float d2 = found_distance_.at<float>(q, 0);
			out.push_back({q, p >= 0 ? packed_slot_[size_t(p)] : -1,
				       std::sqrt(std::max(0.0f, d2))});
		}
		return;
	}
	CV_Assert(rows_.isContinuous());
	for (int q = 0; q < queries.rows; ++q) {
		float d2 = 0.0f;
		const int best = nearest_row(queries.ptr<float>(q), rows_.ptr<float>(),
					     live_.data(), capacity(), &d2);
		out.push_back({q, best, std::sqrt(d2)});
	}
}

} // namespace handtrack
