// Stage 9b: one hand's feature database for the learning phase (ALGORITHM.md
// section 3): a fixed number of SIFT descriptors and a FLANN index over them.
// Input: descriptors to add, descriptors to look up. Output: each query's
// nearest stored descriptor and its L2 distance.
// State: capacity x 128 floats, allocated once; the index over the live rows.
// Cost: add and remove O(capacity) per call; a lookup first rebuilds the
// index if the contents changed since the last one (randomised KD-trees over
// at most capacity rows), then searches flann_checks leaves per query.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace cv::flann
{
class Index;
}

namespace handtrack
{

struct FeatureMatch {
	int query = -1;        // row of the query
	int entry = -1;        // slot in the database, -1 if it is empty
	float distance = 0.0f; // L2 (not squared)
};

class FeatureDatabase
{
public:
	static constexpr int kDescriptorSize = 128; // SIFT

	FeatureDatabase(int capacity, int trees, int checks);
	~FeatureDatabase();
	FeatureDatabase(FeatureDatabase &&) noexcept;
	FeatureDatabase &operator=(FeatureDatabase &&) noexcept;

	int size() const { return size_; }
	int capacity() const { return int(used_.size()); }
	bool empty() const { return size_ == 0; }

	// Adds the rows of descriptors (CV_32F, 128 columns) whose keep flag is set
	// (all if keep is null). When the database is full, each new row replaces
	// the entry used least recently: the one added or last matched longest
	// ago, the lowest slot among equals. So features that keep matching stay,
	// and memory stays at capacity.
	void add(const cv::Mat &descriptors, const std::vector<char> *keep, std::int64_t now);
	void remove(int entry);
	void clear();
	// Marks an entry as used now (it matched), for the replacement policy.
	void touch(int entry, std::int64_t now) { used_[size_t(entry)] = now; }

	// The nearest live entry of each query row, in query order; entry -1 when
	// the database is empty. Deterministic: the index is built from a fixed seed.
	void nearest(const cv::Mat &queries, std::vector<FeatureMatch> &out);

	// Slot contents, for tests: live flag, descriptor row, last use.
	bool live(int entry) const { return live_[size_t(entry)] != 0; }
	const float *descriptor(int entry) const { return rows_.ptr<float>(entry); }
	std::int64_t last_used(int entry) const { return used_[size_t(entry)]; }
	// Times the index was rebuilt (the cost the update policy keeps low).
	std::int64_t rebuilds() const { return rebuilds_; }

private:
	void rebuild();
	int free_slot() const;

	cv::Mat rows_; // capacity x 128, one slot per row
	std::vector<std::int64_t> used_;
	std::vector<char> live_;
	int size_ = 0;
	int trees_, checks_;
	// The live rows packed for the index, and each packed row's slot.
	cv::Mat packed_;
	std::vector<int> packed_slot_;
	int packed_rows_ = 0;
	cv::Mat found_index_, found_distance_;
	std::unique_ptr<cv::flann::Index> index_;
	bool dirty_ = true;
	std::int64_t rebuilds_ = 0;
};

} // namespace handtrack
