#include "handtrack/colour_bins.hpp"
#include "handtrack/config.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace
{

using handtrack::ColourBinner;
using handtrack::Isa;
using handtrack::kGatedBin;
using handtrack::SkinBinning;

constexpr Isa kIsas[] = {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon};

std::string describe(const SkinBinning &b)
{
	std::ostringstream s;
	s << b.hue_bins << "x" << b.sat_bins << " bins, min_value " << b.min_value
	  << ", min_saturation " << b.min_saturation;
	return s.str();
}

// The presets' binnings (the same in both today, and both taken from Config so
// that a change there is tested), the finest (bins = H * 256 + S: H and S
// themselves), and gated and uneven ones.
std::vector<std::pair<std::string, SkinBinning>> binnings()
{
	return {{"default preset", SkinBinning::from(handtrack::Config::defaults().skin)},
		{"thesis preset", SkinBinning::from(handtrack::Config::thesis().skin)},
		{"finest", {180, 256, 0, 0}},
		{"gated", {16, 8, 40, 30}},
		{"uneven", {7, 13, 128, 200}},
		{"single bin", {1, 1, 1, 1}}};
}

// Every 24-bit colour once: pixel i = y * 4096 + x has B = i & 255,
// G = (i >> 8) & 255, R = i >> 16.
const cv::Mat &every_colour()
{
	static const cv::Mat image = [] {
		cv::Mat m(4096, 4096, CV_8UC3);
		for (int y = 0; y < m.rows; ++y) {
			cv::Vec3b *p = m.ptr<cv::Vec3b>(y);
			for (int x = 0; x < m.cols; ++x) {
				const int i = y * 4096 + x;
				p[x] = cv::Vec3b(i & 255, (i >> 8) & 255, i >> 16);
			}
		}
		return m;
	}();
	return image;
}

const cv::Mat &every_colour_hsv()
{
	static const cv::Mat hsv = [] {
		cv::Mat m;
		cv::cvtColor(every_colour(), m, cv::COLOR_BGR2HSV);
		return m;
	}();
	return hsv;
}

// The bins SkinModel's formula gives on cv::cvtColor's HSV, worked out here
// apart from the code under test.
cv::Mat expected_bins(const cv::Mat &hsv, const SkinBinning &b)
{
	cv::Mat bins(hsv.size(), CV_16UC1);
	for (int y = 0; y < hsv.rows; ++y) {
		const cv::Vec3b *p = hsv.ptr<cv::Vec3b>(y);
		std::uint16_t *o = bins.ptr<std::uint16_t>(y);
		for (int x = 0; x < hsv.cols; ++x) {
			const int h = p[x][0], s = p[x][1], v = p[x][2];
			if (v < b.min_value || s < b.min_saturation) {
				o[x] = kGatedBin;
				continue;
			}
			const int hb = std::min(b.hue_bins - 1, h * b.hue_bins / 180);
			const int sb = s * b.sat_bins / 256;
			o[x] = static_cast<std::uint16_t>(hb * b.sat_bins + sb);
		}
	}
	return bins;
}

std::vector<std::int32_t> histogram_of(const cv::Mat &bins, int n)
{
	std::vector<std::int32_t> h(n, 0);
	for (int y = 0; y < bins.rows; ++y)
		for (int x = 0; x < bins.cols; ++x) {
			const std::uint16_t b = bins.at<std::uint16_t>(y, x);
			if (b != kGatedBin)
				++h.at(b);
		}
	return h;
}

// Empty when a and b are equal, else how many and where they first differ.
std::string difference(const cv::Mat &a, const cv::Mat &b)
{
	if (a.size() != b.size() || a.type() != b.type())
		return "size or type differs";
	const cv::Mat diff = a != b;
	const int count = cv::countNonZero(diff.reshape(1));
	if (count == 0)
		return "";
	std::vector<cv::Point> where;
	cv::findNonZero(diff.reshape(1), where);
	const cv::Point p = where.front();
	std::ostringstream s;
	s << count << " values differ, first at (" << p.x << ", " << p.y << "): ";
	if (a.depth() == CV_16U)
		s << a.at<std::uint16_t>(p) << " vs " << b.at<std::uint16_t>(p);
	else
		s << int(a.at<std::uint8_t>(p)) << " vs " << int(b.at<std::uint8_t>(p));
	return s.str();
}

struct Outputs {
	cv::Mat grey, bins;
	std::vector<std::int32_t> counts;
};

Outputs reference(const cv::Mat &bgr, const SkinBinning &b)
{
	Outputs o;
	o.counts.assign(b.bin_count(), -1);
	handtrack::colour_bins_reference(bgr, b, o.grey, o.bins, o.counts);
	return o;
}

Outputs converted(const cv::Mat &bgr, const SkinBinning &b, Isa isa)
{
	ColourBinner binner(b, bgr.size());
	Outputs o;
	o.counts.assign(b.bin_count(), -1);
	std::string error;
	EXPECT_TRUE(binner.convert(bgr, o.grey, o.bins, o.counts, isa, &error)) << error;
	return o;
}

void expect_same(const Outputs &got, const Outputs &want, const std::string &what)
{
	EXPECT_EQ(difference(got.grey, want.grey), "") << "grey, " << what;
	EXPECT_EQ(difference(got.bins, want.bins), "") << "bins, " << what;
	EXPECT_TRUE(got.counts == want.counts) << "counts, " << what;
}

cv::Mat random_bgr(int cols, int rows, std::uint64_t seed)
{
	cv::Mat m(rows, cols, CV_8UC3);
	cv::RNG(seed).fill(m, cv::RNG::UNIFORM, 0, 256);
	return m;
}

// One pixel of every (H, S) pair cv::cvtColor produces (and, for each, the
// smallest and largest V it comes with), so that a binning test covers every
// hue and saturation bin boundary without all 2^24 colours.
const cv::Mat &every_hue_saturation()
{
	static const cv::Mat image = [] {
		const cv::Mat &bgr = every_colour();
		const cv::Mat &hsv = every_colour_hsv();
		std::vector<int> lowest(180 * 256, -1), highest(180 * 256, -1);
		for (int i = 0; i < 4096 * 4096; ++i) {
			const cv::Vec3b p = hsv.at<cv::Vec3b>(i / 4096, i % 4096);
			const int key = p[0] * 256 + p[1];
			if (lowest[key] < 0 ||
			    p[2] < hsv.at<cv::Vec3b>(lowest[key] / 4096, lowest[key] % 4096)[2])
				lowest[key] = i;
			if (highest[key] < 0 ||
			    p[2] > hsv.at<cv::Vec3b>(highest[key] / 4096, highest[key] % 4096)[2])
				highest[key] = i;
		}
		std::vector<cv::Vec3b> pixels;
		for (int key = 0; key < 180 * 256; ++key)
			for (int i : {lowest[key], highest[key]})
				if (i >= 0)
					pixels.push_back(bgr.at<cv::Vec3b>(i / 4096, i % 4096));
		// 100 columns: not a multiple of any vector width.
		pixels.resize((pixels.size() + 99) / 100 * 100, cv::Vec3b(0, 0, 0));
		return cv::Mat(pixels, true).reshape(3, int(pixels.size() / 100));
	}();
	return image;
}

// --- The reference against OpenCV ----------------------------------------

TEST(ColourReference, GreyIsCvtColorsOnEveryColour)
{
	cv::Mat want;
	cv::cvtColor(every_colour(), want, cv::COLOR_BGR2GRAY);
	const Outputs got = reference(every_colour(), binnings()[0].second);
	EXPECT_EQ(difference(got.grey, want), "");
}

TEST(ColourReference, GreyOfBgrIsCvtColorsIntoAViewItKeeps)
{
	cv::Mat want;
	cv::cvtColor(every_colour(), want, cv::COLOR_BGR2GRAY);
	cv::Mat buffer(every_colour().rows + 3, every_colour().cols + 5, CV_8UC1, cv::Scalar(7));
	cv::Mat view = buffer(cv::Rect(2, 1, every_colour().cols, every_colour().rows));
	const uchar *data = view.data;
	handtrack::grey_of_bgr(every_colour(), view);
	EXPECT_EQ(view.data, data); // written where it was, not reallocated
	EXPECT_EQ(cv::norm(view, want, cv::NORM_INF), 0);
	EXPECT_EQ(buffer.at<uchar>(0, 0), 7);
	cv::Mat wrong(3, 3, CV_8UC1);
	EXPECT_THROW(handtrack::grey_of_bgr(every_colour(), wrong), std::invalid_argument);
}

TEST(ColourReference, GreyUsesOpenCvsQ15Weights)
{
	// B = 250 alone: (3735 * 250 + 2^14) >> 15 = 950134 >> 15 = 28, where the
	// Q14 weights would give (1868 * 250 + 2^13) >> 14 = 475192 >> 14 = 29.
	const cv::Mat blue(1, 1, CV_8UC3, cv::Scalar(250, 0, 0));
	EXPECT_EQ(reference(blue, {30, 32, 0, 0}).grey.at<std::uint8_t>(0, 0), 28);
	// B, G, R = 10, 200, 30: (37350 + 3847000 + 293940 + 16384) >> 15
	// = 4194674 >> 15 = 128 (4194304 = 128 * 2^15).
	const cv::Mat mixed(1, 1, CV_8UC3, cv::Scalar(10, 200, 30));
	EXPECT_EQ(reference(mixed, {30, 32, 0, 0}).grey.at<std::uint8_t>(0, 0), 128);
}

TEST(ColourReference, BinsAreCvtColorsHsvBinnedOnEveryColour)
{
	for (const auto &[name, b] : binnings()) {
		const cv::Mat want = expected_bins(every_colour_hsv(), b);
		const Outputs got = reference(every_colour(), b);
		EXPECT_EQ(difference(got.bins, want), "") << name << ": " << describe(b);
		EXPECT_TRUE(got.counts == histogram_of(want, b.bin_count()))
			<< name << ": " << describe(b);
	}
}

TEST(ColourReference, FinestBinningIsHueAndSaturation)
{
	// 180 x 256 bins and no gate: bin = H * 256 + S, so this is cvtColor's H
	// and S themselves, for every colour.
	const cv::Mat &hsv = every_colour_hsv();
	const Outputs got = reference(every_colour(), {180, 256, 0, 0});
	int wrong = 0;
	for (int y = 0; y < hsv.rows; ++y)
		for (int x = 0; x < hsv.cols; ++x) {
			const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
			wrong += got.bins.at<std::uint16_t>(y, x) != p[0] * 256 + p[1];
		}
	EXPECT_EQ(wrong, 0);
	// Every colour counted once; cvtColor's H stays in 0..179.
	std::int64_t total = 0;
	for (std::int32_t c : got.counts)
		total += c;
	EXPECT_EQ(total, 4096 * 4096);
}

TEST(ColourReference, GatesAreInclusive)
{
	// B, G, R = 100, 50, 50: V = 100, S = (50 * round(255 * 4096 / 100) +
	// 2048) >> 12 = (50 * 10445 + 2048) >> 12 = 128, H = 0.
	const cv::Mat one(1, 1, CV_8UC3, cv::Scalar(50, 50, 100));
	EXPECT_NE(reference(one, {30, 32, 100, 128}).bins.at<std::uint16_t>(0, 0), kGatedBin);
	EXPECT_EQ(reference(one, {30, 32, 101, 128}).bins.at<std::uint16_t>(0, 0), kGatedBin);
	EXPECT_EQ(reference(one, {30, 32, 100, 129}).bins.at<std::uint16_t>(0, 0), kGatedBin);
	// H 0 -> hb 0, S 128 -> sb 128 * 32 / 256 = 16.
	EXPECT_EQ(reference(one, {30, 32, 0, 0}).bins.at<std::uint16_t>(0, 0), 16);
}

TEST(ColourReference, EveryHueBinningOnEveryHueSaturationPair)
{
	const cv::Mat &bgr = every_hue_saturation();
	cv::Mat hsv;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	for (int hue_bins = 1; hue_bins <= 180; ++hue_bins)
		for (int sat_bins : {1, 3, 32, 255, 256}) {
			const SkinBinning b{hue_bins, sat_bins, 10, 20};
			ASSERT_EQ(difference(reference(bgr, b).bins, expected_bins(hsv, b)), "")
				<< describe(b);
		}
}

TEST(ColourReference, RejectsBadInput)
{
	cv::Mat grey, bins;
	std::vector<std::int32_t> counts(30 * 32);
	EXPECT_THROW(handtrack::colour_bins_reference(cv::Mat(4, 4, CV_8UC1), {30, 32, 0, 0}, grey,
						      bins, counts),
		     std::invalid_argument);
	EXPECT_THROW(handtrack::colour_bins_reference(cv::Mat(4, 4, CV_8UC3), {0, 32, 0, 0}, grey,
						      bins, counts),
		     std::invalid_argument);
	EXPECT_THROW(handtrack::back_project_reference(cv::Mat(4, 4, CV_8UC1),
						       std::span<const std::uint8_t>(), grey),
		     std::invalid_argument);
}

TEST(ColourBinnerApi, RejectsBadInputWithAMessage)
{
	ColourBinner binner({30, 32, 0, 0}, cv::Size(64, 48));
	cv::Mat grey, bins;
	std::vector<std::int32_t> counts(30 * 32);
	std::string error;
	EXPECT_FALSE(
		binner.convert(cv::Mat(8, 8, CV_8UC1), grey, bins, counts, Isa::Scalar, &error));
	EXPECT_NE(error.find("CV_8UC3"), std::string::npos) << error;
	EXPECT_FALSE(
		binner.convert(cv::Mat(48, 65, CV_8UC3), grey, bins, counts, Isa::Scalar, &error));
	EXPECT_NE(error.find("65x48"), std::string::npos) << error;
	EXPECT_NE(error.find("64x48"), std::string::npos) << error;
	std::vector<std::int32_t> short_counts(30 * 32 - 1);
	EXPECT_FALSE(binner.convert(cv::Mat(8, 8, CV_8UC3), grey, bins, short_counts, Isa::Scalar,
				    &error));
	EXPECT_NE(error.find("counts has 959 entries"), std::string::npos) << error;
	EXPECT_NE(error.find("needs 960"), std::string::npos) << error;
	// Without an error string it still refuses.
	EXPECT_FALSE(binner.convert(cv::Mat(8, 8, CV_16UC3), grey, bins, counts));

	EXPECT_THROW(ColourBinner({181, 32, 0, 0}, cv::Size(8, 8)), std::invalid_argument);
	EXPECT_THROW(ColourBinner({30, 257, 0, 0}, cv::Size(8, 8)), std::invalid_argument);
	EXPECT_THROW(ColourBinner({30, 32, 256, 0}, cv::Size(8, 8)), std::invalid_argument);
	EXPECT_THROW(ColourBinner({30, 32, 0, -1}, cv::Size(8, 8)), std::invalid_argument);
	EXPECT_THROW(handtrack::back_project(cv::Mat(4, 4, CV_8UC1),
					     std::span<const std::uint8_t>(), grey),
		     std::invalid_argument);
	for (Isa isa : kIsas)
		if (!handtrack::isa_available(isa)) {
			const cv::Mat bgr(8, 8, CV_8UC3, cv::Scalar::all(0));
			EXPECT_THROW(binner.convert(bgr, grey, bins, counts, isa),
				     std::invalid_argument)
				<< to_string(isa);
			EXPECT_THROW(handtrack::back_project(cv::Mat(4, 4, CV_16UC1),
							     std::span<const std::uint8_t>(), grey,
							     isa),
				     std::invalid_argument);
		}
}

TEST(ColourBinnerApi, EmptyFrame)
{
	ColourBinner binner({30, 32, 0, 0}, cv::Size(64, 48));
	cv::Mat grey, bins;
	std::vector<std::int32_t> counts(30 * 32, 5);
	ASSERT_TRUE(binner.convert(cv::Mat(0, 0, CV_8UC3), grey, bins, counts));
	EXPECT_TRUE(grey.empty());
	EXPECT_TRUE(bins.empty());
	EXPECT_EQ(std::count(counts.begin(), counts.end(), 0), 30 * 32);
}

TEST(ColourBinnerApi, SkinBinningFromConfig)
{
	handtrack::SkinConfig c;
	c.hue_bins = 12;
	c.sat_bins = 34;
	c.min_value = 56;
	c.min_saturation = 78;
	const SkinBinning b = SkinBinning::from(c);
	EXPECT_EQ(b.hue_bins, 12);
	EXPECT_EQ(b.sat_bins, 34);
	EXPECT_EQ(b.min_value, 56);
	EXPECT_EQ(b.min_saturation, 78);
	EXPECT_EQ(b.bin_count(), 12 * 34);
}

// --- Every ISA against the reference --------------------------------------

class ColourKernel : public ::testing::TestWithParam<Isa>
{
protected:
	void SetUp() override
	{
		isa_ = GetParam();
		if (!handtrack::isa_available(isa_))
			GTEST_SKIP() << to_string(isa_) << " is not available on this build or CPU";
	}
	Isa isa_ = Isa::Scalar;
};

TEST_P(ColourKernel, EveryColourMatchesTheReference)
{
	std::cout << "[          ] running " << to_string(isa_) << "\n";
	for (const auto &[name, b] : binnings()) {
		const Outputs got = converted(every_colour(), b, isa_);
		expect_same(got, reference(every_colour(), b), name + ": " + describe(b));
		// And against OpenCV directly, so that no test depends on the
		// reference alone.
		EXPECT_EQ(difference(got.bins, expected_bins(every_colour_hsv(), b)), "") << name;
	}
	cv::Mat grey;
	cv::cvtColor(every_colour(), grey, cv::COLOR_BGR2GRAY);
	EXPECT_EQ(difference(converted(every_colour(), binnings()[0].second, isa_).grey, grey), "");
}

TEST_P(ColourKernel, EveryHueBinningOnEveryHueSaturationPair)
{
	const cv::Mat &bgr = every_hue_saturation();
	for (int hue_bins = 1; hue_bins <= 180; ++hue_bins)
		for (int sat_bins : {1, 3, 32, 255, 256}) {
			const SkinBinning b{hue_bins, sat_bins, 10, 20};
			const Outputs got = converted(bgr, b, isa_);
			const Outputs want = reference(bgr, b);
			ASSERT_EQ(difference(got.bins, want.bins), "") << describe(b);
			ASSERT_TRUE(got.counts == want.counts) << describe(b);
		}
}

TEST_P(ColourKernel, OddWidths)
{
	std::uint64_t seed = 11;
	for (int cols : {1, 2, 7, 15, 16, 17, 31, 33, 63, 64, 65, 95, 97, 321})
		for (int rows : {1, 3, 8}) {
			const cv::Mat bgr = random_bgr(cols, rows, seed++);
			for (const auto &[name, b] : binnings())
				expect_same(converted(bgr, b, isa_), reference(bgr, b),
					    std::to_string(cols) + "x" + std::to_string(rows) +
						    ", " + name);
		}
}

TEST_P(ColourKernel, NonContinuousRoi)
{
	const cv::Mat big = random_bgr(400, 90, 99);
	const SkinBinning b = binnings()[3].second;
	for (const cv::Rect r :
	     {cv::Rect(3, 5, 37, 21), cv::Rect(0, 0, 399, 90), cv::Rect(50, 40, 321, 50),
	      cv::Rect(1, 1, 7, 60), cv::Rect(390, 0, 1, 90)}) {
		const cv::Mat roi = big(r);
		ASSERT_FALSE(roi.isContinuous());
		expect_same(converted(roi, b, isa_), reference(roi.clone(), b),
			    "roi " + std::to_string(r.x) + "," + std::to_string(r.y) + " " +
				    std::to_string(r.width) + "x" + std::to_string(r.height));
	}
}

TEST_P(ColourKernel, WritesIntoRoisOfTheCallersImages)
{
	const cv::Mat bgr = random_bgr(70, 20, 4);
	const SkinBinning b = binnings()[0].second;
	cv::Mat grey_canvas(40, 90, CV_8UC1, cv::Scalar(77));
	cv::Mat bins_canvas(40, 90, CV_16UC1, cv::Scalar(7777));
	cv::Mat grey = grey_canvas(cv::Rect(10, 12, 70, 20));
	cv::Mat bins = bins_canvas(cv::Rect(5, 3, 70, 20));
	const std::uint8_t *grey_data = grey.data, *bins_data = bins.data;
	ColourBinner binner(b, bgr.size());
	std::vector<std::int32_t> counts(b.bin_count());
	ASSERT_TRUE(binner.convert(bgr, grey, bins, counts, isa_));
	EXPECT_EQ(grey.data, grey_data);
	EXPECT_EQ(bins.data, bins_data);
	const Outputs want = reference(bgr, b);
	EXPECT_EQ(difference(grey, want.grey), "");
	EXPECT_EQ(difference(bins, want.bins), "");
	grey.setTo(77);
	bins.setTo(7777);
	EXPECT_EQ(cv::countNonZero(grey_canvas != 77), 0);
	EXPECT_EQ(cv::countNonZero(bins_canvas != 7777), 0);
}

TEST_P(ColourKernel, NoReallocationAtTheSameSize)
{
	const SkinBinning b = binnings()[0].second;
	ColourBinner binner(b, cv::Size(320, 240));
	cv::Mat grey, bins;
	std::vector<std::int32_t> counts(b.bin_count());
	ASSERT_TRUE(binner.convert(random_bgr(320, 240, 1), grey, bins, counts, isa_));
	const std::uint8_t *grey_data = grey.data, *bins_data = bins.data;
	for (std::uint64_t seed = 2; seed < 6; ++seed) {
		const cv::Mat bgr = random_bgr(320, 240, seed);
		ASSERT_TRUE(binner.convert(bgr, grey, bins, counts, isa_));
		EXPECT_EQ(grey.data, grey_data);
		EXPECT_EQ(bins.data, bins_data);
		// Zeroed then filled: this frame's counts only.
		EXPECT_TRUE(counts == reference(bgr, b).counts) << "seed " << seed;
	}
	// A smaller frame: the same binner, outputs resized.
	ASSERT_TRUE(binner.convert(random_bgr(160, 120, 9), grey, bins, counts, isa_));
	EXPECT_EQ(grey.size(), cv::Size(160, 120));
	EXPECT_EQ(bins.size(), cv::Size(160, 120));
}

TEST_P(ColourKernel, ConstantAndExtremeColours)
{
	// Grey pixels (diff 0, S 0, H 0), black, white, the primaries and their
	// neighbours, where the V == R / V == G precedence and H's wrap decide.
	std::vector<cv::Vec3b> colours;
	for (int v : {0, 1, 127, 254, 255})
		colours.emplace_back(v, v, v);
	for (int a : {0, 1, 254, 255})
		for (int c : {0, 1, 254, 255}) {
			colours.emplace_back(255, a, c);
			colours.emplace_back(a, 255, c);
			colours.emplace_back(a, c, 255);
		}
	// Three times over, so that every vector width sees them in all lanes.
	const std::size_t distinct = colours.size();
	for (int repeat = 0; repeat < 2; ++repeat)
		colours.insert(colours.end(), colours.begin(), colours.begin() + distinct);
	const cv::Mat bgr = cv::Mat(colours, true).reshape(3, 1);
	cv::Mat hsv;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	for (const auto &[name, b] : binnings()) {
		const Outputs got = converted(bgr, b, isa_);
		expect_same(got, reference(bgr, b), name);
		EXPECT_EQ(difference(got.bins, expected_bins(hsv, b)), "") << name;
	}
}

// Frames of every clip in the eval data (first, 10th and 20th), at capture size
// and at the tracker's 320 px width.
std::vector<std::pair<std::string, cv::Mat>> real_frames()
{
	std::vector<std::pair<std::string, cv::Mat>> out;
	const std::filesystem::path clips = handtrack::test::data_dir() / "eval/clips";
	if (!std::filesystem::is_directory(clips))
		return out;
	std::set<std::filesystem::path> files;
	for (const auto &entry : std::filesystem::directory_iterator(clips))
		if (entry.path().extension() == ".mp4")
			files.insert(entry.path());
	for (const std::filesystem::path &file : files) {
		cv::VideoCapture in(file.string());
		cv::Mat frame;
		for (int i = 0; i <= 20 && in.read(frame); ++i) {
			if (i % 10 != 0)
				continue;
			const std::string name =
				file.stem().string() + " frame " + std::to_string(i);
			out.emplace_back(name, frame.clone());
			cv::Mat small;
			cv::resize(frame, small,
				   cv::Size(320, std::max(1, frame.rows * 320 / frame.cols)), 0, 0,
				   cv::INTER_AREA);
			out.emplace_back(name + " at 320", small);
		}
	}
	return out;
}

TEST_P(ColourKernel, RealFrames)
{
	static const std::vector<std::pair<std::string, cv::Mat>> frames = real_frames();
	if (frames.empty())
		GTEST_SKIP() << "no clips under " << handtrack::test::data_dir() / "eval/clips"
			     << " (set HANDTRACK_DATA)";
	const SkinBinning b = binnings()[0].second;
	const SkinBinning gated = binnings()[3].second;
	for (const auto &[name, bgr] : frames) {
		cv::Mat hsv, grey;
		cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		for (const SkinBinning &binning : {b, gated}) {
			const Outputs got = converted(bgr, binning, isa_);
			expect_same(got, reference(bgr, binning), name);
			const cv::Mat want = expected_bins(hsv, binning);
			EXPECT_EQ(difference(got.bins, want), "") << name;
			EXPECT_TRUE(got.counts == histogram_of(want, binning.bin_count())) << name;
			EXPECT_EQ(difference(got.grey, grey), "") << name;
		}
	}
	std::cout << "[          ] " << frames.size() << " real frames\n";
}

// --- back_project ----------------------------------------------------------

// Bins over 0..n-1 with about a tenth gated.
cv::Mat random_bins(int cols, int rows, int n, std::uint64_t seed)
{
	cv::RNG rng(seed);
	cv::Mat bins(rows, cols, CV_16UC1);
	for (int y = 0; y < rows; ++y)
		for (int x = 0; x < cols; ++x)
			bins.at<std::uint16_t>(y, x) =
				rng.uniform(0, 10) == 0
					? kGatedBin
					: static_cast<std::uint16_t>(rng.uniform(0, n));
	return bins;
}

cv::Mat plain_back_projection(const cv::Mat &bins, const std::vector<std::uint8_t> &lut)
{
	cv::Mat prob(bins.size(), CV_8UC1);
	for (int y = 0; y < bins.rows; ++y)
		for (int x = 0; x < bins.cols; ++x) {
			const std::uint16_t b = bins.at<std::uint16_t>(y, x);
			prob.at<std::uint8_t>(y, x) = b == kGatedBin ? 0 : lut.at(b);
		}
	return prob;
}

TEST_P(ColourKernel, BackProjectIsTheTableOfEachBin)
{
	// 1 << 16: a table of every 16-bit value, looked up without the bound.
	for (const int n : {1, 30 * 32, 180 * 256, 1 << 16}) {
		std::vector<std::uint8_t> lut(n);
		cv::RNG rng(n);
		for (std::uint8_t &v : lut)
			v = static_cast<std::uint8_t>(rng.uniform(1, 256)); // 0 only for gated
		if (n == 1 << 16)
			lut.back() = 0; // kGatedBin's entry
		std::uint64_t seed = 3;
		for (int cols : {1, 7, 33, 64, 321, 640})
			for (int rows : {1, 5}) {
				const cv::Mat bins = random_bins(cols, rows, n, seed++);
				cv::Mat prob;
				handtrack::back_project(bins, lut, prob, isa_);
				const cv::Mat want = plain_back_projection(bins, lut);
				EXPECT_EQ(difference(prob, want), "") << cols << "x" << rows;
				cv::Mat ref;
				handtrack::back_project_reference(bins, lut, ref);
				EXPECT_EQ(difference(prob, ref), "") << cols << "x" << rows;
				cv::Mat bare;
				handtrack::back_project(bins, lut.data(), bare, isa_);
				EXPECT_EQ(difference(bare, want), "")
					<< "bare table, " << cols << "x" << rows;
			}
		// A non-continuous ROI, and no reallocation at the same size.
		const cv::Mat big = random_bins(400, 30, n, 77);
		const cv::Mat roi = big(cv::Rect(3, 2, 333, 25));
		cv::Mat prob;
		handtrack::back_project(roi, lut, prob, isa_);
		EXPECT_EQ(difference(prob, plain_back_projection(roi, lut)), "");
		const std::uint8_t *data = prob.data;
		handtrack::back_project(roi, lut, prob, isa_);
		EXPECT_EQ(prob.data, data);
	}
}

TEST_P(ColourKernel, BackProjectOfBinsPastTheTableIsZero)
{
	// A table of 10: bins 10, 11, 500, 65534 and kGatedBin give 0, whatever
	// lane they fall in.
	const std::vector<std::uint8_t> lut = {9, 8, 7, 6, 5, 4, 3, 2, 1, 200};
	const std::uint16_t values[] = {0, 9, 10, 11, 500, 65534, kGatedBin, 3};
	cv::Mat bins(3, 97, CV_16UC1);
	for (int i = 0; i < int(bins.total()); ++i)
		bins.at<std::uint16_t>(i / 97, i % 97) = values[(i * 5) % 8];
	cv::Mat prob;
	handtrack::back_project(bins, lut, prob, isa_);
	for (int i = 0; i < int(bins.total()); ++i) {
		const std::uint16_t b = bins.at<std::uint16_t>(i / 97, i % 97);
		ASSERT_EQ(int(prob.at<std::uint8_t>(i / 97, i % 97)), b < 10 ? lut[b] : 0)
			<< "bin " << b << " at " << i;
	}
	const std::vector<std::uint8_t> too_big(65537, 1);
	EXPECT_THROW(handtrack::back_project(bins, too_big, prob, isa_), std::invalid_argument);
	// A table of every value must map kGatedBin to 0.
	const std::vector<std::uint8_t> gated_not_zero(65536, 1);
	EXPECT_THROW(handtrack::back_project(bins, gated_not_zero, prob, isa_),
		     std::invalid_argument);
}

TEST_P(ColourKernel, ConvertThenBackProjectIsSkinModelsLookup)
{
	// What SkinModel::segment computes from an HSV frame, for a table that
	// gives each bin its own value.
	const SkinBinning b = binnings()[3].second;
	const cv::Mat bgr = random_bgr(161, 43, 21);
	std::vector<std::uint8_t> lut(b.bin_count());
	for (int i = 0; i < b.bin_count(); ++i)
		lut[i] = static_cast<std::uint8_t>(1 + i % 255);
	ColourBinner binner(b, bgr.size());
	cv::Mat grey, bins, prob;
	std::vector<std::int32_t> counts(b.bin_count());
	ASSERT_TRUE(binner.convert(bgr, grey, bins, counts, isa_));
	handtrack::back_project(bins, lut, prob, isa_);
	cv::Mat hsv;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	cv::Mat want(bgr.size(), CV_8UC1);
	for (int y = 0; y < hsv.rows; ++y)
		for (int x = 0; x < hsv.cols; ++x) {
			const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
			std::uint8_t v = 0;
			if (p[2] >= b.min_value && p[1] >= b.min_saturation)
				v = lut[std::min(b.hue_bins - 1, p[0] * b.hue_bins / 180) *
						b.sat_bins +
					p[1] * b.sat_bins / 256];
			want.at<std::uint8_t>(y, x) = v;
		}
	EXPECT_EQ(difference(prob, want), "");
}

INSTANTIATE_TEST_SUITE_P(Colour, ColourKernel, ::testing::ValuesIn(kIsas),
			 [](const ::testing::TestParamInfo<Isa> &info) {
				 return std::string(to_string(info.param));
			 });

} // namespace
