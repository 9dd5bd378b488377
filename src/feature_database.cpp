#include "handtrack/feature_database.hpp"

#include <opencv2/flann.hpp>

#include <cmath>
#include <stdexcept>

namespace handtrack
{

FeatureDatabase::FeatureDatabase(int capacity, int trees, int checks)
    : rows_(capacity, kDescriptorSize, CV_32F, cv::Scalar(0)), used_(size_t(capacity), 0),
      live_(size_t(capacity), 0), trees_(trees), checks_(checks),
      packed_(capacity, kDescriptorSize, CV_32F, cv::Scalar(0)), packed_slot_(size_t(capacity), -1)
{
	if (capacity < 1)
		throw std::invalid_argument("feature database capacity must be at least 1");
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
		dirty_ = true;
	}
}

void FeatureDatabase::remove(int entry)
{
	if (!live_[size_t(entry)])
		return;
	live_[size_t(entry)] = 0;
	used_[size_t(entry)] = 0;
	--size_;
	dirty_ = true;
}

void FeatureDatabase::clear()
{
	std::fill(live_.begin(), live_.end(), 0);
	std::fill(used_.begin(), used_.end(), 0);
	size_ = 0;
	dirty_ = true;
}

void FeatureDatabase::rebuild()
{
	packed_rows_ = 0;
	for (size_t i = 0; i < live_.size(); ++i)
		if (live_[i]) {
			rows_.row(int(i)).copyTo(packed_.row(packed_rows_));
			packed_slot_[size_t(packed_rows_++)] = int(i);
		}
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
	dirty_ = false;
	++rebuilds_;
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
	if (dirty_)
		rebuild();
	index_->knnSearch(queries, found_index_, found_distance_, 1,
			  cv::flann::SearchParams(checks_));
	for (int q = 0; q < queries.rows; ++q) {
		const int packed = found_index_.at<int>(q, 0);
		// FLANN's L2 is the squared distance.
		const float d2 = found_distance_.at<float>(q, 0);
		out.push_back({q, packed >= 0 ? packed_slot_[size_t(packed)] : -1,
			       std::sqrt(std::max(0.0f, d2))});
	}
}

} // namespace handtrack
