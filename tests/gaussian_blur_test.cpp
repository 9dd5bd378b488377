#include "handtrack/gaussian_blur.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace handtrack;

namespace
{

constexpr int kIsolatedReplicate = cv::BORDER_REPLICATE | cv::BORDER_ISOLATED;

// The hand features' sigma for a shrink by s, and their kernel side for it.
double antialias_sigma(double s)
{
	return s > 1.0 ? 0.5 * std::sqrt(s * s - 1.0) : 0.0;
}

int kernel_side(double sigma)
{
	return sigma > 0.0 ? 2 * int(std::ceil(3.0 * sigma)) + 1 : 1;
}

std::string describe(cv::Size size, cv::Size ksize, double sigma_x, double sigma_y)
{
	std::ostringstream s;
	s.precision(17);
	s << size << " ksize " << ksize << " sigma " << sigma_x << ", " << sigma_y;
	return s.str();
}

// Ours against cv::GaussianBlur; the number of pixels that differ.
int differing(ExactGaussianBlur &blur, const cv::Mat &src, cv::Size ksize, double sigma_x,
	      double sigma_y)
{
	cv::Mat ours, theirs;
	if (!blur.blur(src, ours, ksize, sigma_x, sigma_y))
		return -1;
	cv::GaussianBlur(src, theirs, ksize, sigma_x, sigma_y, kIsolatedReplicate);
	if (ours.size() != theirs.size() || ours.type() != theirs.type())
		return -2;
	return cv::countNonZero(ours != theirs);
}

} // namespace

TEST(ExactGaussianBlur, WorkedByHand)
{
	// n = 3, sigma = 0.5: the outer taps are exp(-1^2 / (2 * 0.25)) = exp(-2) = 0.135335
	// before normalising, the centre 1; over their sum 1.270671 they are 0.106507 and
	// 0.786986. 0.106507 * 256 = 27.27 rounds to 27, and the centre is 256 - 2 * 27 = 202.
	std::uint16_t taps[3];
	ASSERT_TRUE(ExactGaussianBlur::fixed_kernel(3, 0.5, taps));
	EXPECT_EQ(taps[0], 27);
	EXPECT_EQ(taps[1], 202);
	EXPECT_EQ(taps[2], 27);

	// A row 0, 100, 200 (replicated past its ends): 27 * 100 = 2700 -> 2700 / 256 = 10.55
	// rounds to 11; 202 * 100 + 27 * 200 = 25600 -> exactly 100; 27 * 100 + 229 * 200 = 48500
	// -> 189.45 -> 189.
	ExactGaussianBlur blur;
	const cv::Mat row = (cv::Mat_<uchar>(1, 3) << 0, 100, 200);
	cv::Mat dst;
	ASSERT_TRUE(blur.blur(row, dst, cv::Size(3, 1), 0.5, 0.0));
	ASSERT_EQ(dst.size(), cv::Size(3, 1));
	EXPECT_EQ(dst.at<uchar>(0, 0), 11);
	EXPECT_EQ(dst.at<uchar>(0, 1), 100);
	EXPECT_EQ(dst.at<uchar>(0, 2), 189);

	// 255 at the centre of a 3x3 image, 3x3 taps: each output 255 * kx * ky / 65536, half up:
	// corners 255 * 27 * 27 = 185895 -> 2.84 -> 3; edges 255 * 27 * 202 -> 21.22 -> 21;
	// the centre 255 * 202 * 202 -> 158.77 -> 159. The replicated border repeats zeros.
	cv::Mat impulse(3, 3, CV_8UC1, cv::Scalar(0));
	impulse.at<uchar>(1, 1) = 255;
	ASSERT_TRUE(blur.blur(impulse, dst, cv::Size(3, 3), 0.5, 0.5));
	const cv::Mat expected = (cv::Mat_<uchar>(3, 3) << 3, 21, 3, 21, 159, 21, 3, 21, 3);
	EXPECT_EQ(cv::countNonZero(dst != expected), 0) << dst;

	EXPECT_EQ(differing(blur, row, cv::Size(3, 1), 0.5, 0.0), 0);
	EXPECT_EQ(differing(blur, impulse, cv::Size(3, 3), 0.5, 0.5), 0);
}

// Our doubles are cv::getGaussianKernel's to 1e-12 of each (OpenCV's software exp is some
// ulps off std::exp, so not bit for bit), over the hand features' sigmas and a few others;
// the fixed-point taps are the ones OpenCV's error diffusion makes of OpenCV's own doubles,
// with every scaled value at least 1e-9 from a rounding boundary, far more than those
// differences could move it; they sum to 256, are symmetric, and give cv::GaussianBlur's
// pixels on an impulse and a step, predicted here from the taps alone.
TEST(ExactGaussianBlur, KernelsAreOpenCvs)
{
	std::vector<std::pair<int, double>> cases;
	for (int i = 1; i <= 7000; ++i) {
		const double sigma = antialias_sigma(1.0 + i / 1000.0);
		cases.emplace_back(kernel_side(sigma), sigma);
	}
	for (auto c : std::vector<std::pair<int, double>>{
		     {3, 0.1}, {5, 3.0}, {7, 1.0}, {9, 0.3}, {25, 2.5}, {129, 21.0}, {129, 0.7}})
		cases.push_back(c);

	ExactGaussianBlur blur;
	double nearest = 1.0;
	for (std::size_t c = 0; c < cases.size(); ++c) {
		const auto [n, sigma] = cases[c];
		SCOPED_TRACE(describe(cv::Size(), cv::Size(n, n), sigma, sigma));
		std::vector<double> k(n);
		ASSERT_TRUE(ExactGaussianBlur::kernel(n, sigma, k.data()));
		const cv::Mat theirs = cv::getGaussianKernel(n, sigma, CV_64F);
		// (Plus 1e-300: far tails underflow to 0 in one and to a subnormal in the other.)
		for (int i = 0; i < n; ++i)
			ASSERT_LE(std::abs(k[i] - theirs.at<double>(i)),
				  1e-12 * theirs.at<double>(i) + 1e-300)
				<< "tap " << i;

		// OpenCV's diffusion (smooth.dispatch.cpp): outer taps first, each k * 256 plus
		// the last one's rounding error, rounded half to even; the centre takes the rest.
		std::vector<int> expected(n);
		double carry = 0.0;
		int outer = 0;
		for (int i = 0; i < n / 2; ++i) {
			const double scaled = theirs.at<double>(i) * 256.0 + carry;
			const double whole = std::nearbyint(scaled);
			nearest = std::min(nearest, std::abs(std::abs(scaled - whole) - 0.5));
			carry = scaled - whole;
			expected[i] = expected[n - 1 - i] = int(whole);
			outer += int(whole);
		}
		expected[n / 2] = 256 - 2 * outer;

		std::vector<std::uint16_t> taps(n);
		ASSERT_TRUE(ExactGaussianBlur::fixed_kernel(n, sigma, taps.data()));
		int sum = 0;
		for (int i = 0; i < n; ++i) {
			ASSERT_EQ(taps[i], expected[i]) << "tap " << i;
			sum += taps[i];
			EXPECT_EQ(taps[i], taps[n - 1 - i]);
		}
		ASSERT_EQ(sum, 256);
		if (c % 10 != 0 && c < 7000)
			continue;

		// An impulse of 255 in a row 2n + 1 long, and a step from 0 to 255 at its centre:
		// output x sees source x + i - n / 2 through tap i.
		const int length = 2 * n + 1, centre = n, r = n / 2;
		cv::Mat impulse(1, length, CV_8UC1, cv::Scalar(0)), step = impulse.clone();
		impulse.at<uchar>(0, centre) = 255;
		step.colRange(centre, length).setTo(255);
		cv::Mat theirs_impulse, theirs_step;
		cv::GaussianBlur(impulse, theirs_impulse, cv::Size(n, 1), sigma, 0.0,
				 kIsolatedReplicate);
		cv::GaussianBlur(step, theirs_step, cv::Size(n, 1), sigma, 0.0, kIsolatedReplicate);
		for (int x = 0; x < length; ++x) {
			std::uint32_t at = 0, past = 0;
			for (int i = 0; i < n; ++i) {
				const int from = x + i - r;
				at += from == centre ? taps[i] : 0;
				past += from >= centre ? taps[i] : 0;
			}
			// The row pass's 8 fraction bits, a column pass of one tap of 256 (16
			// bits), half up.
			EXPECT_EQ(int(theirs_impulse.at<uchar>(0, x)),
				  int((255 * at * 256 + 32768) >> 16))
				<< "impulse x " << x;
			EXPECT_EQ(int(theirs_step.at<uchar>(0, x)),
				  int((255 * past * 256 + 32768) >> 16))
				<< "step x " << x;
		}
		EXPECT_EQ(differing(blur, impulse, cv::Size(n, 1), sigma, 0.0), 0);
		EXPECT_EQ(differing(blur, step, cv::Size(n, 1), sigma, 0.0), 0);
	}
	EXPECT_GT(nearest, 1e-9);

	// Two dimensions, different taps across and down: a 2-D impulse gives each output
	// 255 * kx * ky with 16 fraction bits, half up.
	const int nx = 9, ny = 5;
	const double sx = 1.3, sy = 0.8;
	std::uint16_t kx[nx], ky[ny];
	ASSERT_TRUE(ExactGaussianBlur::fixed_kernel(nx, sx, kx));
	ASSERT_TRUE(ExactGaussianBlur::fixed_kernel(ny, sy, ky));
	cv::Mat impulse(2 * ny + 1, 2 * nx + 1, CV_8UC1, cv::Scalar(0));
	impulse.at<uchar>(ny, nx) = 255;
	cv::Mat theirs;
	cv::GaussianBlur(impulse, theirs, cv::Size(nx, ny), sx, sy, kIsolatedReplicate);
	for (int y = 0; y < impulse.rows; ++y)
		for (int x = 0; x < impulse.cols; ++x) {
			const int i = nx - x + nx / 2, j = ny - y + ny / 2;
			const std::uint32_t weight =
				(i >= 0 && i < nx && j >= 0 && j < ny) ? kx[i] * ky[j] : 0;
			EXPECT_EQ(int(theirs.at<uchar>(y, x)), int((255 * weight + 32768) >> 16))
				<< "x " << x << " y " << y;
		}
	EXPECT_EQ(differing(blur, impulse, cv::Size(nx, ny), sx, sy), 0);
}

// The hand features' use: crops of real frames (views), each side 1 to 300 pixels, sigma and
// kernel side from the formula for shrinks s in (1, 8] per axis, or no filtering along one.
TEST(ExactGaussianBlur, EqualsOpenCvOnRealFrameCrops)
{
	const int per_frame = test::emulated() ? 15 : 60;
	std::mt19937 rng(20261217);
	ExactGaussianBlur blur;
	int frames = 0, crops = 0, mixed = 0;
	test::for_eval_frames({0, 40}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat grey;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		std::uniform_int_distribution<int> width(1, std::min(300, grey.cols));
		std::uniform_int_distribution<int> height(1, std::min(300, grey.rows));
		std::uniform_real_distribution<double> shrink(1.0, 8.0);
		std::uniform_int_distribution<int> form(0, 5);
		for (int c = 0; c < per_frame; ++c) {
			const int w = width(rng), h = height(rng);
			const int x = std::uniform_int_distribution<int>(0, grey.cols - w)(rng);
			const int y = std::uniform_int_distribution<int>(0, grey.rows - h)(rng);
			const cv::Mat crop = grey(cv::Rect(x, y, w, h));
			// One in six unfiltered across, one in six down; the rest both ways.
			const int f = form(rng);
			// 9 - [1, 8): shrinks in (1, 8].
			double sigma_x = antialias_sigma(9.0 - shrink(rng));
			double sigma_y = antialias_sigma(9.0 - shrink(rng));
			if (f == 0)
				sigma_x = 0.0;
			if (f == 1)
				sigma_y = 0.0;
			mixed += (sigma_x == 0.0 || sigma_y == 0.0) ? 1 : 0;
			const cv::Size ksize(kernel_side(sigma_x), kernel_side(sigma_y));
			ASSERT_EQ(differing(blur, crop, ksize, sigma_x, sigma_y), 0)
				<< clip << " frame " << index << " crop at " << x << "," << y << " "
				<< describe(crop.size(), ksize, sigma_x, sigma_y);
			++crops;
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
	EXPECT_EQ(crops, frames * per_frame);
	EXPECT_GT(mixed, 0);
}

// Images smaller than the kernel's radius, where the replicated border repeats the edge
// pixels many times over; as views of a larger image whose other pixels must not count.
TEST(ExactGaussianBlur, TinyImagesWithLargeKernels)
{
	cv::Mat parent(20, 20, CV_8UC1);
	cv::RNG(7).fill(parent, cv::RNG::UNIFORM, 0, 256);
	ExactGaussianBlur blur;
	struct Case {
		cv::Size ksize;
		double sigma_x, sigma_y;
	};
	const Case cases[] = {{{49, 49}, 7.9, 7.9}, {{3, 3}, 0.4, 0.4},  {{129, 129}, 21.0, 21.0},
			      {{1, 25}, 0.0, 4.0},  {{25, 1}, 4.0, 0.0}, {{17, 9}, 2.7, 1.4},
			      {{11, 11}, 1.8, 0.0}, {{5, 5}, 1.0, 1.0}};
	for (cv::Size size : {cv::Size(1, 1), cv::Size(2, 3), cv::Size(5, 1), cv::Size(1, 5),
			      cv::Size(3, 2), cv::Size(7, 7), cv::Size(20, 20)})
		for (const Case &c : cases) {
			const cv::Mat view = parent(cv::Rect(std::min(5, 20 - size.width),
							     std::min(3, 20 - size.height),
							     size.width, size.height));
			EXPECT_EQ(differing(blur, view, c.ksize, c.sigma_x, c.sigma_y), 0)
				<< describe(size, c.ksize, c.sigma_x, c.sigma_y);
		}
}

TEST(ExactGaussianBlur, RefusesWhatItDoesNotCover)
{
	ExactGaussianBlur blur;
	const cv::Mat grey(10, 10, CV_8UC1, cv::Scalar(9));
	cv::Mat dst(4, 4, CV_8UC1, cv::Scalar(5));
	const uchar *data = dst.data;
	EXPECT_FALSE(blur.blur(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(1)), dst, {3, 3}, 1, 1));
	EXPECT_FALSE(blur.blur(cv::Mat(10, 10, CV_16UC1, cv::Scalar(1)), dst, {3, 3}, 1, 1));
	EXPECT_FALSE(blur.blur(cv::Mat(), dst, {3, 3}, 1, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {4, 3}, 1, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {3, 2}, 1, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {0, 0}, 1, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {-3, 3}, 1, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {131, 3}, 22, 1));
	EXPECT_FALSE(blur.blur(grey, dst, {3, 3}, 0, 0));
	EXPECT_FALSE(blur.blur(grey, dst, {3, 1}, -1, 0));
	EXPECT_FALSE(blur.blur(grey, dst, {3, 3}, std::nan(""), 1));
	EXPECT_EQ(dst.data, data);
	EXPECT_EQ(dst.size(), cv::Size(4, 4));
	EXPECT_EQ(cv::countNonZero(dst != 5), 0);
	EXPECT_FALSE(ExactGaussianBlur::kernel(4, 1.0, nullptr));
	EXPECT_FALSE(ExactGaussianBlur::fixed_kernel(3, 0.0, nullptr));
	// Covered: sigma_y 0 takes sigma_x, as OpenCV does.
	cv::Mat noise(10, 10, CV_8UC1);
	cv::RNG(5).fill(noise, cv::RNG::UNIFORM, 0, 256);
	EXPECT_EQ(differing(blur, noise, {5, 5}, 1.2, 0.0), 0);
	EXPECT_EQ(differing(blur, noise, {5, 7}, 1.2, 0.0), 0);
}

// Once sized, a call of the same size or a smaller one writes where the last one did; the
// output may be the next call's source.
TEST(ExactGaussianBlur, ReusesItsBuffers)
{
	cv::Mat img(120, 90, CV_8UC1);
	cv::RNG(3).fill(img, cv::RNG::UNIFORM, 0, 256);
	ExactGaussianBlur blur;
	cv::Mat a, b, c;
	ASSERT_TRUE(blur.blur(img, a, {9, 7}, 1.4, 1.1));
	const uchar *data = a.data;
	const cv::Mat first = a.clone();
	ASSERT_TRUE(blur.blur(img, b, {9, 7}, 1.4, 1.1));
	EXPECT_EQ(b.data, data);
	EXPECT_EQ(cv::countNonZero(b != first), 0);
	ASSERT_TRUE(blur.blur(img(cv::Rect(10, 20, 40, 30)), c, {5, 13}, 0.9, 2.0));
	EXPECT_EQ(c.data, data);
	EXPECT_EQ(c.size(), cv::Size(40, 30));

	ExactGaussianBlur sized(cv::Size(200, 200));
	ASSERT_TRUE(sized.blur(img, a, {3, 3}, 0.6, 0.6));
	data = a.data;
	ASSERT_TRUE(sized.blur(cv::Mat(200, 150, CV_8UC1, cv::Scalar(1)), a, {3, 3}, 0.6, 0.6));
	EXPECT_EQ(a.data, data);

	// In place: its own output as the source.
	ASSERT_TRUE(sized.blur(img, a, {7, 7}, 1.0, 1.0));
	const cv::Mat once = a.clone();
	ASSERT_TRUE(sized.blur(a, b, {7, 7}, 1.0, 1.0));
	EXPECT_EQ(b.data, data);
	cv::Mat twice;
	cv::GaussianBlur(once, twice, {7, 7}, 1.0, 1.0, kIsolatedReplicate);
	EXPECT_EQ(cv::countNonZero(b != twice), 0);
}
