#include "handtrack/lbp.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace
{

using handtrack::Isa;
using handtrack::LbpVariant;

constexpr LbpVariant kVariants[] = {LbpVariant::Original, LbpVariant::Extended,
				    LbpVariant::Uniform};

cv::Mat from_rows(const std::vector<std::vector<int>> &rows)
{
	cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()), CV_8UC1);
	for (int y = 0; y < m.rows; ++y)
		for (int x = 0; x < m.cols; ++x)
			m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(rows[y][x]);
	return m;
}

cv::Mat random_grey(int cols, int rows, std::uint64_t seed)
{
	cv::Mat grey(rows, cols, CV_8UC1);
	cv::RNG rng(seed);
	rng.fill(grey, cv::RNG::UNIFORM, 0, 256);
	return grey;
}

// Empty when a and b are equal, else where they first differ.
std::string difference(const cv::Mat &a, const cv::Mat &b)
{
	if (a.size() != b.size() || a.type() != b.type())
		return "size or type differs";
	if (cv::countNonZero(a != b) == 0)
		return "";
	for (int y = 0; y < a.rows; ++y)
		for (int x = 0; x < a.cols; ++x)
			if (a.at<std::uint8_t>(y, x) != b.at<std::uint8_t>(y, x)) {
				std::ostringstream s;
				s << cv::countNonZero(a != b) << " codes differ, first at (" << x
				  << ", " << y << "): " << int(a.at<std::uint8_t>(y, x)) << " vs "
				  << int(b.at<std::uint8_t>(y, x));
				return s.str();
			}
	return "";
}

cv::Mat reference(const cv::Mat &grey, LbpVariant v)
{
	cv::Mat codes;
	handtrack::lbp_reference(grey, v, codes);
	return codes;
}

// The 3x3 image of the OLBP examples. Neighbour p of (x, y), counter-clockwise
// from the right (lbp.cpp): p0 (x+1,y) p1 (x+1,y-1) p2 (x,y-1) p3 (x-1,y-1)
// p4 (x-1,y) p5 (x-1,y+1) p6 (x,y+1) p7 (x+1,y+1).
cv::Mat olbp_example()
{
	return from_rows({{10, 20, 30}, {40, 50, 60}, {70, 80, 90}});
}

TEST(LbpReference, OlbpInteriorPixel)
{
	// Centre 50: p0 60 >= 50 (1), p1 30, p2 20, p3 10, p4 40 (0), p5 70,
	// p6 80, p7 90 (1): 1 + 32 + 64 + 128 = 225.
	EXPECT_EQ(reference(olbp_example(), LbpVariant::Original).at<std::uint8_t>(1, 1), 225);
}

TEST(LbpReference, OlbpBorderPixelsReplicate)
{
	const cv::Mat codes = reference(olbp_example(), LbpVariant::Original);
	// (2, 2) = 90, outside pixels clamp to the edge: p0 (3,2) -> 90 (1),
	// p1 (3,1) -> 60, p2 60, p3 50, p4 80, p5 (1,3) -> 80 (0),
	// p6 (2,3) -> 90, p7 (3,3) -> 90 (1): 1 + 64 + 128 = 193.
	EXPECT_EQ(codes.at<std::uint8_t>(2, 2), 193);
	// (2, 0) = 30: p0 (3,0) -> 30, p1 (3,-1) -> 30, p2 (2,-1) -> 30 (1),
	// p3 (1,-1) -> 20, p4 20 (0), p5 50, p6 60, p7 (3,1) -> 60 (1):
	// 1 + 2 + 4 + 32 + 64 + 128 = 231.
	EXPECT_EQ(codes.at<std::uint8_t>(0, 2), 231);
}

// 5x5, all 10 except: the centre (2,2) = c, the axis point p6 of the centre
// (2,4) = c, and the cell of the centre's diagonal p1, direction (+1,-1):
// inner (3,1) = 100, outer in x (4,1) = 200, outer in y (3,0) = 0,
// outer (4,0) = 50.
cv::Mat elbp_example(int c)
{
	cv::Mat m(5, 5, CV_8UC1, cv::Scalar(10));
	m.at<std::uint8_t>(2, 2) = static_cast<std::uint8_t>(c);
	m.at<std::uint8_t>(4, 2) = static_cast<std::uint8_t>(c);
	m.at<std::uint8_t>(1, 3) = 100;
	m.at<std::uint8_t>(1, 4) = 200;
	m.at<std::uint8_t>(0, 3) = 0;
	m.at<std::uint8_t>(0, 4) = 50;
	return m;
}

TEST(LbpReference, ElbpDiagonalUsesFixedPointWeights)
{
	// Diagonal p1 of the centre: S = 88*100 + 62*200 + 62*0 + 44*50 = 23400,
	// and 256*91 = 23296 <= 23400 < 23552 = 256*92. Every other diagonal cell
	// is all 10s (S = 2560), the axis points p0, p2, p4 are 10 and p6 equals
	// the centre (>=, so set).
	// Centre 91: p1 and p6 set, 2 + 64 = 66. Centre 92: only p6, 64.
	EXPECT_EQ(reference(elbp_example(91), LbpVariant::Extended).at<std::uint8_t>(2, 2), 66);
	EXPECT_EQ(reference(elbp_example(92), LbpVariant::Extended).at<std::uint8_t>(2, 2), 64);
}

TEST(LbpReference, ElbpBorderPixelReplicates)
{
	// (4, 0) = 50 in elbp_example(91), the top-right corner:
	// p0 (6,0) -> 50 (1); p1: all four cell pixels clamp to (4,0), S = 256*50
	// (1); p2 (4,-2) -> 50 (1);
	// p3, direction (-1,-1): (3,-1) -> 0, (2,-1) -> 10, (3,-2) -> 0,
	// (2,-2) -> 10, S = 62*10 + 44*10 = 1060 < 12800 (0); p4 (2,0) = 10 (0);
	// p5, direction (-1,+1): (3,1) = 100, (2,1) = 10, (3,2) = 10, (2,2) = 91,
	// S = 8800 + 620 + 620 + 4004 = 14044 >= 12800 (1); p6 (4,2) = 10 (0);
	// p7, direction (+1,+1): (5,1) -> 200, (6,1) -> 200, (5,2) -> 10,
	// (6,2) -> 10, S = 17600 + 12400 + 620 + 440 = 31060 (1).
	// 1 + 2 + 4 + 32 + 128 = 167.
	EXPECT_EQ(reference(elbp_example(91), LbpVariant::Extended).at<std::uint8_t>(0, 4), 167);
}

TEST(LbpReference, UlbpMapsElbpThroughTheTable)
{
	// 66 = 01000010b and 167 = 10100111b have four transitions: 58.
	// 64 = 01000000b is uniform; the uniform codes below it are 0, the runs
	// of ones with top bit 0..5 (1 + 2 + ... + 6 = 21): label 22.
	const cv::Mat c91 = reference(elbp_example(91), LbpVariant::Uniform);
	EXPECT_EQ(c91.at<std::uint8_t>(2, 2), 58);
	EXPECT_EQ(c91.at<std::uint8_t>(0, 4), 58);
	EXPECT_EQ(reference(elbp_example(92), LbpVariant::Uniform).at<std::uint8_t>(2, 2), 22);
}

TEST(LbpReference, SinglePixelHasEveryNeighbourEqual)
{
	// Every neighbour replicates the pixel: all eight bits set (diagonals:
	// S = 256 g >= 256 g), and 255 is the largest uniform code, label 57.
	const cv::Mat one(1, 1, CV_8UC1, cv::Scalar(37));
	EXPECT_EQ(reference(one, LbpVariant::Original).at<std::uint8_t>(0, 0), 255);
	EXPECT_EQ(reference(one, LbpVariant::Extended).at<std::uint8_t>(0, 0), 255);
	EXPECT_EQ(reference(one, LbpVariant::Uniform).at<std::uint8_t>(0, 0), 57);
}

TEST(LbpUniformTable, Labels)
{
	const auto &table = handtrack::uniform_lbp_table();
	std::set<int> uniform_labels;
	int non_uniform = 0;
	int previous = -1;
	for (int code = 0; code < 256; ++code) {
		const int label = table[code];
		ASSERT_LE(label, 58) << "code " << code;
		if (label == 58) {
			++non_uniform;
			continue;
		}
		// Increasing code order.
		EXPECT_EQ(label, previous + 1) << "code " << code;
		previous = label;
		uniform_labels.insert(label);
	}
	// 0, 255, and a run of 1..7 ones at one of 8 rotations: 2 + 7 * 8 = 58.
	EXPECT_EQ(uniform_labels.size(), 58u);
	EXPECT_EQ(non_uniform, 256 - 58);
	EXPECT_EQ(table[0], 0);
	EXPECT_EQ(table[1], 1);
	EXPECT_EQ(table[2], 2);
	EXPECT_EQ(table[3], 3);
	EXPECT_EQ(table[4], 4);
	EXPECT_EQ(table[5], 58); // 00000101b: four transitions
	// Below 128: 0 and the runs with top bit 0..6, 1 + (1 + ... + 7) = 29.
	EXPECT_EQ(table[128], 29);
	EXPECT_EQ(table[129], 30); // 10000001b, the next uniform code after 128
	EXPECT_EQ(table[255], 57); // the largest uniform code
	EXPECT_EQ(table[254], 56);
	EXPECT_EQ(table[0b01010101], 58);
	// Between 11100000b and 11110000b come the wrapped runs 11100001b,
	// 11100011b, 11100111b and 11101111b.
	EXPECT_EQ(table[0b11110000], table[0b11100000] + 5);
}

TEST(LbpNames, RoundTrip)
{
	for (LbpVariant v : kVariants) {
		LbpVariant parsed{};
		ASSERT_TRUE(handtrack::parse_lbp_variant(handtrack::to_string(v), parsed));
		EXPECT_EQ(parsed, v);
	}
	EXPECT_EQ(handtrack::to_string(LbpVariant::Original), "olbp");
	EXPECT_EQ(handtrack::to_string(LbpVariant::Extended), "elbp");
	EXPECT_EQ(handtrack::to_string(LbpVariant::Uniform), "ulbp");
	LbpVariant untouched = LbpVariant::Extended;
	EXPECT_FALSE(handtrack::parse_lbp_variant("lbp", untouched));
	EXPECT_FALSE(handtrack::parse_lbp_variant("OLBP", untouched));
	EXPECT_EQ(untouched, LbpVariant::Extended);
	EXPECT_EQ(handtrack::to_string(Isa::Scalar), "scalar");
	EXPECT_EQ(handtrack::to_string(Isa::Sse2), "sse2");
	EXPECT_EQ(handtrack::to_string(Isa::Avx2), "avx2");
	EXPECT_EQ(handtrack::to_string(Isa::Neon), "neon");
}

TEST(LbpIsa, AvailabilityMatchesThisBuild)
{
	EXPECT_TRUE(handtrack::isa_available(Isa::Scalar));
#if defined(__x86_64__)
	// SSE2 is part of x86-64; AVX2 depends on the CPU.
	EXPECT_TRUE(handtrack::isa_available(Isa::Sse2));
	EXPECT_EQ(handtrack::isa_available(Isa::Avx2), __builtin_cpu_supports("avx2") != 0);
	EXPECT_FALSE(handtrack::isa_available(Isa::Neon));
	EXPECT_EQ(handtrack::best_isa(), __builtin_cpu_supports("avx2") ? Isa::Avx2 : Isa::Sse2);
#elif defined(__aarch64__)
	EXPECT_TRUE(handtrack::isa_available(Isa::Neon));
	EXPECT_EQ(handtrack::best_isa(), Isa::Neon);
#elif defined(__arm__) && (defined(__ARM_NEON) || defined(__ARM_NEON__))
	// 32-bit ARM built for a NEON CPU (the armhf toolchain's CPU flags): the kernels are
	// there and the CPU must report NEON, so that the NEON tests below run, not skip.
	EXPECT_TRUE(handtrack::isa_available(Isa::Neon));
	EXPECT_EQ(handtrack::best_isa(), Isa::Neon);
#endif
	std::string available;
	for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon})
		if (handtrack::isa_available(isa))
			available += " " + std::string(handtrack::to_string(isa));
	std::cout << "[          ] LBP instruction sets available:" << available
		  << "; best: " << handtrack::to_string(handtrack::best_isa()) << "\n";
}

// A 640x480 noise frame whose ELBP codes take all 256 values, so that comparing
// the ULBP kernels on it covers the label of every code.
cv::Mat every_code_frame()
{
	return random_grey(640, 480, 1);
}

TEST(LbpReference, RandomFrameHitsEveryElbpCode)
{
	const cv::Mat codes = reference(every_code_frame(), LbpVariant::Extended);
	std::vector<bool> seen(256, false);
	for (int y = 0; y < codes.rows; ++y)
		for (int x = 0; x < codes.cols; ++x)
			seen[codes.at<std::uint8_t>(y, x)] = true;
	EXPECT_EQ(std::count(seen.begin(), seen.end(), true), 256);
}

TEST(LbpReference, RejectsNonGreyInput)
{
	const cv::Mat colour(4, 4, CV_8UC3, cv::Scalar::all(0));
	cv::Mat codes;
	EXPECT_THROW(handtrack::lbp_reference(colour, LbpVariant::Original, codes),
		     std::invalid_argument);
}

TEST(LbpReference, EmptyImageGivesEmptyCodes)
{
	cv::Mat codes(3, 3, CV_8UC1);
	handtrack::lbp_reference(cv::Mat(), LbpVariant::Extended, codes);
	EXPECT_TRUE(codes.empty());
}

// Each ISA x variant against the reference. Unavailable ISAs are skipped with
// a message, so the log shows which kernels actually ran.
class LbpKernel : public ::testing::TestWithParam<std::tuple<Isa, LbpVariant>>
{
protected:
	void SetUp() override
	{
		isa_ = std::get<0>(GetParam());
		variant_ = std::get<1>(GetParam());
		if (!handtrack::isa_available(isa_))
			GTEST_SKIP() << to_string(isa_) << " is not available on this build or CPU";
	}

	// The kernel's codes for grey, checked against the reference.
	void expect_matches_reference(const cv::Mat &grey, const std::string &what)
	{
		cv::Mat codes;
		handtrack::lbp(grey, variant_, codes, isa_);
		EXPECT_EQ(difference(codes, reference(grey.clone(), variant_)), "") << what;
	}

	Isa isa_ = Isa::Scalar;
	LbpVariant variant_ = LbpVariant::Original;
};

TEST_P(LbpKernel, RandomImagesOfManySizes)
{
	const cv::Size sizes[] = {{1, 1},   {1, 17},  {17, 1}, {2, 2},     {3, 3},
				  {15, 7},  {16, 16}, {31, 5}, {33, 33},   {40, 30},
				  {63, 2},  {64, 64}, {65, 9}, {640, 480}, {641, 3},
				  {5, 40},  {20, 20}, {34, 5}, {35, 6},    {36, 7},
				  {37, 37}, {66, 4},  {67, 5}, {68, 68},   {100, 3}};
	std::uint64_t seed = 7;
	for (const cv::Size &s : sizes) {
		const cv::Mat grey = random_grey(s.width, s.height, seed++);
		expect_matches_reference(grey,
					 std::to_string(s.width) + "x" + std::to_string(s.height));
	}
}

TEST_P(LbpKernel, FrameWithEveryElbpCode)
{
	std::cout << "[          ] running " << to_string(isa_) << " " << to_string(variant_)
		  << "\n";
	expect_matches_reference(every_code_frame(), "every_code_frame");
}

TEST_P(LbpKernel, NonContinuousRoi)
{
	const cv::Mat big = random_grey(120, 90, 99);
	for (const cv::Rect r : {cv::Rect(3, 5, 37, 21), cv::Rect(0, 0, 119, 90),
				 cv::Rect(50, 40, 70, 50), cv::Rect(1, 1, 2, 60)}) {
		const cv::Mat roi = big(r);
		ASSERT_FALSE(roi.isContinuous() && r.height > 1);
		// Against the reference of a continuous copy: the ROI's border
		// replicates its own edge, not the pixels of the bigger image.
		expect_matches_reference(
			roi, "roi " + std::to_string(r.x) + "," + std::to_string(r.y) + " " +
				     std::to_string(r.width) + "x" + std::to_string(r.height));
	}
}

TEST_P(LbpKernel, ConstantImagesSetEveryBit)
{
	// Every neighbour (and every diagonal sample, S = 256 g) equals the
	// centre: code 255, the largest uniform code, label 57.
	const int expected = variant_ == LbpVariant::Uniform ? 57 : 255;
	for (int value : {0, 1, 128, 254, 255}) {
		const cv::Mat grey(37, 70, CV_8UC1, cv::Scalar(value));
		cv::Mat codes;
		handtrack::lbp(grey, variant_, codes, isa_);
		EXPECT_EQ(cv::countNonZero(codes != expected), 0) << "value " << value;
	}
}

TEST_P(LbpKernel, ExtremeValues)
{
	// Only 0 and 255: the diagonal sums reach 255 * 256 = 65280, the top of a
	// 16-bit lane.
	cv::Mat grey = random_grey(97, 41, 5);
	grey = (grey > 127);
	expect_matches_reference(grey, "random 0/255");
	cv::Mat checker(40, 70, CV_8UC1);
	for (int y = 0; y < checker.rows; ++y)
		for (int x = 0; x < checker.cols; ++x)
			checker.at<std::uint8_t>(y, x) = ((x + y) % 2) ? 255 : 0;
	expect_matches_reference(checker, "checkerboard");
	cv::Mat stripes(33, 66, CV_8UC1);
	for (int y = 0; y < stripes.rows; ++y)
		for (int x = 0; x < stripes.cols; ++x)
			stripes.at<std::uint8_t>(y, x) = (x / 2 + y / 3) % 2 ? 255 : 254;
	expect_matches_reference(stripes, "stripes of 254 and 255");
}

TEST_P(LbpKernel, ReusesTheCallersBuffer)
{
	const cv::Mat grey = random_grey(64, 48, 3);
	cv::Mat codes;
	handtrack::lbp(grey, variant_, codes, isa_);
	const std::uint8_t *data = codes.data;
	handtrack::lbp(grey, variant_, codes, isa_);
	EXPECT_EQ(codes.data, data);
	EXPECT_EQ(difference(codes, reference(grey, variant_)), "");

	// A wrong size is reallocated.
	cv::Mat small(3, 3, CV_8UC1);
	handtrack::lbp(grey, variant_, small, isa_);
	EXPECT_EQ(small.size(), grey.size());
	EXPECT_EQ(small.type(), CV_8UC1);
}

TEST_P(LbpKernel, WritesIntoARoiOfTheCallersImage)
{
	const cv::Mat grey = random_grey(50, 20, 4);
	cv::Mat canvas(40, 90, CV_8UC1, cv::Scalar(77));
	cv::Mat window = canvas(cv::Rect(10, 12, 50, 20));
	const std::uint8_t *data = window.data;
	handtrack::lbp(grey, variant_, window, isa_);
	EXPECT_EQ(window.data, data);
	EXPECT_EQ(difference(window, reference(grey, variant_)), "");
	cv::Mat outside = canvas.clone();
	outside(cv::Rect(10, 12, 50, 20)).setTo(77);
	EXPECT_EQ(cv::countNonZero(outside != 77), 0);
}

TEST_P(LbpKernel, InPlace)
{
	const cv::Mat grey = random_grey(70, 30, 8);
	const cv::Mat expected = reference(grey, variant_);
	cv::Mat both = grey.clone();
	handtrack::lbp(both, variant_, both, isa_);
	EXPECT_EQ(difference(both, expected), "");
}

std::string kernel_name(const ::testing::TestParamInfo<std::tuple<Isa, LbpVariant>> &info)
{
	return std::string(to_string(std::get<0>(info.param))) + "_" +
	       std::string(to_string(std::get<1>(info.param)));
}

INSTANTIATE_TEST_SUITE_P(Lbp, LbpKernel,
			 ::testing::Combine(::testing::Values(Isa::Scalar, Isa::Sse2, Isa::Avx2,
							      Isa::Neon),
					    ::testing::ValuesIn(kVariants)),
			 kernel_name);

} // namespace
