// Stage 9b: one hand's feature database for the learning phase (ALGORITHM.md
// section 3): a fixed number of SIFT descriptors, searched exactly (trees 0) or through
// a FLANN index (the thesis' matcher).
// Input: descriptors to add, descriptors to look up. Output: each query's
// nearest stored descriptor and its L2 distance.
// State: capacity x 128 floats, allocated once; a FLANN index over the rows
// live at its last build; the entries written since (the staged ones).
// Cost: add and remove O(capacity) per call. A lookup searches the index
// (flann_checks leaves) and the staged entries by brute force; the index is
// rebuilt only once the staged entries, or the indexed entries changed since,
// pass rebuild_fraction of it, so a rebuild (about 3.5 ms for 500 rows and 4
// trees) is paid once per that many new features, not per frame.
// Exact search (trees 0) compares each query with every live entry: no index, nothing
// allocated per lookup, about 40 queries x 500 entries in 0.3 ms (bench/learning_bench.cpp);
// it finds the true nearest, which the KD-trees miss for some queries.
#pragma once

#include "handtrack/config.hpp"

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

	// trees 0: exact search; kernels Fast: handtrack's loop, which allocates nothing;
	// Reference: cv::batchDistance over the live rows. (The two round a distance's last
	// bits differently: their sums run in another order.)
	FeatureDatabase(int capacity, int trees, int checks, double rebuild_fraction = 0.25,
			Kernels kernels = Kernels::Fast);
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
	// Times the index was rebuilt, and entries a lookup now searches by brute force.
	std::int64_t rebuilds() const { return rebuilds_; }
	int staged() const { return int(staged_.size()); }

private:
	void rebuild();
	void pack_live_rows();
	void nearest_exact(const cv::Mat &queries, std::vector<FeatureMatch> &out);
	int free_slot() const;
	// A slot's contents changed: it is staged, and its indexed copy (if any) stale.
	void changed(int slot);
	float distance_squared(const float *query, int slot) const;

	cv::Mat rows_; // capacity x 128, one slot per row
	std::vector<std::int64_t> used_;
	std::vector<char> live_;
	int size_ = 0;
	int trees_, checks_;
	double rebuild_fraction_;
	Kernels kernels_;
	// The index: the rows live at its build, packed, and each packed row's slot.
	cv::Mat packed_;
	std::vector<int> packed_slot_;
	int packed_rows_ = 0;
	std::vector<int> slot_packed_;   // per slot: its row in packed_, or -1
	std::vector<char> packed_stale_; // per packed row: its slot changed since
	int stale_ = 0;
	std::vector<int> staged_; // slots written since the build (each once)
	std::vector<char> is_staged_;
	cv::Mat found_index_, found_distance_;
	std::unique_ptr<cv::flann::Index> index_;
	std::int64_t rebuilds_ = 0;
};

} // namespace handtrack
