// The per-hand feature database: bounded size, the replacement policy, FLANN
// lookups checked against brute force, determinism. Descriptors are real
// SIFT descriptors of real hand photographs where the data is present.
#include "handtrack/feature_database.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <limits>

namespace
{

using handtrack::FeatureDatabase;
using handtrack::FeatureMatch;

// SIFT descriptors of the sign-digit photographs, in file order; empty without the data.
cv::Mat real_descriptors(int wanted)
{
	const std::filesystem::path dir = handtrack::test::data_dir() / "hands/sign_digits/3";
	if (!std::filesystem::is_directory(dir))
		return {};
	std::vector<std::filesystem::path> files;
	for (const auto &e : std::filesystem::directory_iterator(dir))
		files.push_back(e.path());
	std::sort(files.begin(), files.end());
	cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
	cv::Mat all;
	for (const auto &f : files) {
		const cv::Mat grey = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
		if (grey.empty())
			continue;
		std::vector<cv::KeyPoint> k;
		cv::Mat d;
		sift->detectAndCompute(grey, cv::noArray(), k, d);
		all.push_back(d);
		if (all.rows >= wanted)
			break;
	}
	return all.rows >= wanted ? all.rowRange(0, wanted).clone() : cv::Mat();
}

// Brute force: the nearest live entry's slot and its L2 distance.
std::pair<int, float> brute_nearest(const FeatureDatabase &db, const float *q)
{
	int best = -1;
	double best_d = std::numeric_limits<double>::infinity();
	for (int e = 0; e < db.capacity(); ++e) {
		if (!db.live(e))
			continue;
		double s = 0;
		for (int i = 0; i < FeatureDatabase::kDescriptorSize; ++i) {
			const double d = double(q[i]) - db.descriptor(e)[i];
			s += d * d;
		}
		if (s < best_d) {
			best_d = s;
			best = e;
		}
	}
	return {best, float(std::sqrt(best_d))};
}

cv::Mat row_of(float value)
{
	return cv::Mat(1, FeatureDatabase::kDescriptorSize, CV_32F, cv::Scalar(value));
}

} // namespace

TEST(FeatureDatabase, ReplacesTheLeastRecentlyUsedEntry)
{
	FeatureDatabase db(4, 1, 16);
	for (int t = 1; t <= 4; ++t)
		db.add(row_of(float(t)), nullptr, t); // slot t-1 holds value t, used at t
	ASSERT_EQ(db.size(), 4);
	db.touch(0, 5); // slot 0 matched: now the most recent
	db.add(row_of(10.0f), nullptr, 6);
	// Slot 1 (used at 2) was the oldest; slot 0 survives its match.
	EXPECT_EQ(db.size(), 4);
	EXPECT_EQ(db.descriptor(0)[0], 1.0f);
	EXPECT_EQ(db.descriptor(1)[0], 10.0f);
	EXPECT_EQ(db.last_used(1), 6);
	db.add(row_of(11.0f), nullptr, 7); // now slot 2 (used at 3)
	EXPECT_EQ(db.descriptor(2)[0], 11.0f);
	// A removed slot is reused before anything is replaced.
	db.remove(3);
	EXPECT_EQ(db.size(), 3);
	db.add(row_of(12.0f), nullptr, 8);
	EXPECT_EQ(db.size(), 4);
	EXPECT_EQ(db.descriptor(3)[0], 12.0f);
	EXPECT_EQ(db.descriptor(0)[0], 1.0f);
}

TEST(FeatureDatabase, AddsOnlyTheKeptRows)
{
	FeatureDatabase db(8, 1, 16);
	cv::Mat rows;
	for (int i = 0; i < 5; ++i)
		rows.push_back(row_of(float(i)));
	const std::vector<char> keep{1, 0, 1, 0, 0};
	db.add(rows, &keep, 1);
	ASSERT_EQ(db.size(), 2);
	EXPECT_EQ(db.descriptor(0)[0], 0.0f);
	EXPECT_EQ(db.descriptor(1)[0], 2.0f);
}

TEST(FeatureDatabase, NeverExceedsItsCapacityOver10000Frames)
{
	// Real descriptors, fed as a hand's would be for 10,000 frames: each frame
	// adds 20-60 of them, touches a few; the size never passes the capacity and
	// the storage never moves (fixed memory).
	cv::Mat pool = real_descriptors(600);
	if (pool.empty()) {
		cv::RNG rng(7);
		pool.create(600, FeatureDatabase::kDescriptorSize, CV_32F);
		rng.fill(pool, cv::RNG::UNIFORM, 0, 255);
	}
	constexpr int kCapacity = 300;
	FeatureDatabase db(kCapacity, 4, 32);
	const float *storage = db.descriptor(0);
	cv::RNG rng(11);
	int max_size = 0;
	for (int frame = 0; frame < 10000; ++frame) {
		const int n = rng.uniform(20, 61);
		const int from = rng.uniform(0, pool.rows - n);
		db.add(pool.rowRange(from, from + n), nullptr, frame);
		for (int k = 0; k < 3; ++k)
			db.touch(rng.uniform(0, kCapacity), frame);
		if (frame % 7 == 0)
			db.remove(rng.uniform(0, kCapacity));
		max_size = std::max(max_size, db.size());
		ASSERT_LE(db.size(), kCapacity) << "frame " << frame;
	}
	EXPECT_EQ(max_size, kCapacity);
	EXPECT_EQ(db.descriptor(0), storage);
	EXPECT_EQ(db.capacity(), kCapacity);
}

TEST(FeatureDatabase, FindsStoredDescriptorsExactlyAndAgreesWithBruteForce)
{
	cv::Mat pool = real_descriptors(400);
	if (pool.empty())
		GTEST_SKIP() << "no hand photographs under " << handtrack::test::data_dir()
			     << "/hands/sign_digits (set HANDTRACK_DATA)";
	FeatureDatabase db(300, 4, 2000);
	db.add(pool.rowRange(0, 300), nullptr, 1);
	std::vector<FeatureMatch> found;
	// A stored descriptor is its own nearest neighbour, at distance 0.
	db.nearest(pool.rowRange(0, 300), found);
	ASSERT_EQ(found.size(), 300u);
	int exact = 0;
	for (const FeatureMatch &m : found) {
		EXPECT_EQ(m.distance, 0.0f) << "query " << m.query;
		// Duplicated descriptors may answer with an equal twin.
		const auto [slot, d] = brute_nearest(db, pool.ptr<float>(m.query));
		EXPECT_EQ(d, 0.0f);
		exact += m.entry == m.query;
	}
	EXPECT_GE(exact, 290);
	// Unseen descriptors: with checks well above the size the trees are searched
	// through, so the answer is brute force's, and the distance is its L2.
	db.nearest(pool.rowRange(300, 400), found);
	for (const FeatureMatch &m : found) {
		const auto [slot, d] = brute_nearest(db, pool.ptr<float>(300 + m.query));
		EXPECT_NEAR(m.distance, d, 1e-3f * d) << "query " << m.query;
	}
}

TEST(FeatureDatabase, IsDeterministicAndLeavesTheCallersRandomSequenceAlone)
{
	cv::Mat pool = real_descriptors(500);
	if (pool.empty())
		GTEST_SKIP() << "no hand photographs under " << handtrack::test::data_dir();
	std::vector<FeatureMatch> first, again;
	for (std::vector<FeatureMatch> *out : {&first, &again}) {
		// Whatever state the thread's RNG is in, the trees are the same.
		cv::theRNG() = cv::RNG(out == &first ? 1 : 99);
		FeatureDatabase db(400, 4, 8); // few checks: an approximate search
		db.add(pool.rowRange(0, 400), nullptr, 1);
		const std::uint64_t before = cv::theRNG().state;
		db.nearest(pool.rowRange(400, 500), *out);
		EXPECT_EQ(cv::theRNG().state, before);
		EXPECT_EQ(db.rebuilds(), 1);
		db.nearest(pool.rowRange(400, 500), *out); // unchanged: no rebuild
		EXPECT_EQ(db.rebuilds(), 1);
	}
	ASSERT_EQ(first.size(), again.size());
	for (size_t i = 0; i < first.size(); ++i) {
		EXPECT_EQ(first[i].entry, again[i].entry);
		EXPECT_EQ(first[i].distance, again[i].distance);
	}
}

TEST(FeatureDatabase, AnEmptyDatabaseMatchesNothing)
{
	FeatureDatabase db(10, 4, 32);
	std::vector<FeatureMatch> found;
	db.nearest(row_of(1.0f), found);
	ASSERT_EQ(found.size(), 1u);
	EXPECT_EQ(found[0].entry, -1);
	db.add(row_of(1.0f), nullptr, 1);
	db.clear();
	EXPECT_TRUE(db.empty());
	db.nearest(row_of(1.0f), found);
	EXPECT_EQ(found[0].entry, -1);
}

TEST(FeatureDatabase, NewEntriesAreFoundBeforeTheIndexIsRebuilt)
{
	// 100 entries indexed; 20 more (a fifth: below the rebuild fraction of a
	// quarter) are searched by brute force beside the index, and found exactly.
	cv::Mat pool = real_descriptors(130);
	if (pool.empty()) {
		pool.create(130, FeatureDatabase::kDescriptorSize, CV_32F);
		cv::RNG(3).fill(pool, cv::RNG::UNIFORM, 0, 255);
	}
	FeatureDatabase db(200, 4, 64, 0.25);
	db.add(pool.rowRange(0, 100), nullptr, 1);
	std::vector<FeatureMatch> found;
	db.nearest(pool.rowRange(0, 1), found);
	ASSERT_EQ(db.rebuilds(), 1);
	db.add(pool.rowRange(100, 120), nullptr, 2);
	EXPECT_EQ(db.staged(), 20);
	db.nearest(pool.rowRange(100, 120), found);
	EXPECT_EQ(db.rebuilds(), 1); // not rebuilt
	for (const FeatureMatch &m : found) {
		EXPECT_EQ(m.entry, 100 + m.query);
		EXPECT_EQ(m.distance, 0.0f);
	}
	// A removed indexed entry is never answered, though the index still holds it.
	db.remove(5);
	db.nearest(pool.rowRange(5, 6), found);
	EXPECT_NE(found[0].entry, 5);
	EXPECT_EQ(found[0].entry, brute_nearest(db, pool.ptr<float>(5)).first);
	// Past a quarter of the index (26 staged > 25), the next lookup rebuilds.
	db.add(pool.rowRange(120, 126), nullptr, 3);
	db.nearest(pool.rowRange(0, 1), found);
	EXPECT_EQ(db.rebuilds(), 2);
	EXPECT_EQ(db.staged(), 0);
}

TEST(FeatureDatabase, RebuildFractionZeroRebuildsOnEveryChange)
{
	FeatureDatabase db(10, 1, 16, 0.0);
	std::vector<FeatureMatch> found;
	for (int i = 1; i <= 3; ++i) {
		db.add(row_of(float(i)), nullptr, i);
		db.nearest(row_of(0.0f), found);
		EXPECT_EQ(db.rebuilds(), i);
		EXPECT_EQ(found[0].entry, 0); // value 1 is nearest to 0
	}
}

// Exact search (no trees): the nearest live entry, in both kernels; the fast loop's
// distance is its eight lanes' float sums (lane j over elements j, j + 8, ...), added
// pairwise, bit for bit.
TEST(FeatureDatabase, ExactSearchFindsTheNearestLiveEntryInBothKernels)
{
	cv::Mat pool = real_descriptors(400);
	if (pool.empty())
		GTEST_SKIP() << "no hand photographs under " << handtrack::test::data_dir()
			     << "/hands/sign_digits (set HANDTRACK_DATA)";
	FeatureDatabase fast(300, 0, 1, 0.25, handtrack::Kernels::Fast);
	FeatureDatabase reference(300, 0, 1, 0.25, handtrack::Kernels::Reference);
	for (FeatureDatabase *db : {&fast, &reference}) {
		db->add(pool.rowRange(0, 300), nullptr, 1);
		for (int e = 0; e < 300; e += 7)
			db->remove(e); // holes: removed entries must never answer
	}
	std::vector<FeatureMatch> a, b;
	const cv::Mat queries = pool.rowRange(300, 400);
	fast.nearest(queries, a);
	reference.nearest(queries, b);
	ASSERT_EQ(a.size(), 100u);
	ASSERT_EQ(b.size(), 100u);
	for (int q = 0; q < 100; ++q) {
		const auto [slot, d] = brute_nearest(fast, queries.ptr<float>(q));
		EXPECT_EQ(a[q].entry, slot) << "query " << q;
		EXPECT_EQ(b[q].entry, slot) << "query " << q;
		EXPECT_NE(slot % 7, 0);
		float lane[8] = {};
		const float *x = queries.ptr<float>(q), *y = fast.descriptor(slot);
		for (int i = 0; i < FeatureDatabase::kDescriptorSize; ++i)
			lane[i % 8] += (x[i] - y[i]) * (x[i] - y[i]);
		const float sum = ((lane[0] + lane[4]) + (lane[1] + lane[5])) +
				  ((lane[2] + lane[6]) + (lane[3] + lane[7]));
		EXPECT_EQ(a[q].distance, std::sqrt(sum)) << "query " << q;
		EXPECT_NEAR(b[q].distance, d, 1e-5f * d) << "query " << q;
	}
	// A stored descriptor is its own nearest, at 0.
	fast.nearest(pool.rowRange(1, 2), a);
	EXPECT_EQ(a[0].entry, 1);
	EXPECT_EQ(a[0].distance, 0.0f);
}
