#include "handtrack/downscale.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

using namespace handtrack;

TEST(Downscale, BlockMeansByHand)
{
	// 2x2 blocks: (1+2+3+4+2)/4 = 3 (2.5 rounds up); (0+0+0+1+2)/4 = 0 (0.25 down);
	// (255*4+2)/4 = 255; (1+1+0+0+2)/4 = 1 (0.5 up).
	const cv::Mat src = (cv::Mat_<uchar>(2, 8) << 1, 2, 0, 0, 255, 255, 1, 1, //
			     3, 4, 0, 1, 255, 255, 0, 0);
	cv::Mat dst;
	ASSERT_TRUE(area_downscale(src, 2, dst));
	EXPECT_EQ(dst.size(), cv::Size(4, 1));
	EXPECT_EQ(dst.at<uchar>(0, 0), 3);
	EXPECT_EQ(dst.at<uchar>(0, 1), 0);
	EXPECT_EQ(dst.at<uchar>(0, 2), 255);
	EXPECT_EQ(dst.at<uchar>(0, 3), 1);
	// 3x3 of 0..8: 36 / 9 = 4. 4x4 blocks of sum 8 and 24: 0.5 and 1.5 round to even,
	// 0 and 2.
	const cv::Mat nine = (cv::Mat_<uchar>(3, 3) << 0, 1, 2, 3, 4, 5, 6, 7, 8);
	ASSERT_TRUE(area_downscale(nine, 3, dst));
	EXPECT_EQ(dst.size(), cv::Size(1, 1));
	EXPECT_EQ(dst.at<uchar>(0, 0), 4);
	cv::Mat sixteen(4, 8, CV_8U, cv::Scalar(0));
	sixteen(cv::Rect(0, 0, 4, 2)).setTo(1);
	sixteen(cv::Rect(4, 0, 4, 3)).setTo(2);
	ASSERT_TRUE(area_downscale(sixteen, 4, dst));
	EXPECT_EQ(dst.at<uchar>(0, 0), 0);
	EXPECT_EQ(dst.at<uchar>(0, 1), 2);
}

TEST(Downscale, RefusesOtherTypesAndFactors)
{
	cv::Mat dst(3, 3, CV_8U, cv::Scalar(5));
	EXPECT_FALSE(area_downscale(cv::Mat(8, 8, CV_16U), 2, dst));
	EXPECT_FALSE(area_downscale(cv::Mat(8, 8, CV_8UC4), 2, dst));
	EXPECT_FALSE(area_downscale(cv::Mat(8, 8, CV_8U), 0, dst));
	EXPECT_FALSE(area_downscale(cv::Mat(8, 8, CV_8U), 9, dst));
	EXPECT_FALSE(area_downscale(cv::Mat(8, 9, CV_8U), 2, dst)); // 9 columns
	EXPECT_FALSE(area_downscale(cv::Mat(9, 8, CV_8U), 2, dst));
	EXPECT_EQ(dst.size(), cv::Size(3, 3));
	EXPECT_EQ(whole_factor({640, 480}, 320), 2);
	EXPECT_EQ(whole_factor({1280, 720}, 320), 4);
	EXPECT_EQ(whole_factor({640, 480}, 300), 0);
	EXPECT_EQ(whole_factor({640, 481}, 320), 0);
	EXPECT_EQ(whole_factor({640, 480}, 0), 0);
}

// The pixels cv::resize gives with INTER_AREA at a whole factor, on real frames in colour
// and grey, at factors 2, 3 and 4, whole and through a view.
// Factor 2's vector path against the scalar loop, its oracle: every width from 2 to 200
// pixels (the vector steps and the scalar tail after them), grey and colour, random bytes and
// all-255 blocks (the largest sums), views with padded rows.
TEST(Downscale, VectorHalvingIsTheScalarLoopsBytes)
{
	cv::RNG rng(2);
	int compared = 0;
	for (int type : {CV_8UC1, CV_8UC3})
		for (int cols = 2; cols <= 200; cols += 2) {
			cv::Mat parent(8, cols + 6, type);
			rng.fill(parent, cv::RNG::UNIFORM, 0, 256);
			parent.row(2).setTo(cv::Scalar::all(255));
			parent.row(3).setTo(cv::Scalar::all(255));
			const cv::Mat img = parent(cv::Rect(3, 0, cols, 8));
			cv::Mat scalar;
			ASSERT_TRUE(area_downscale(img, 2, scalar, nullptr, Isa::Scalar));
			for (Isa isa : {Isa::Sse2, Isa::Avx2, Isa::Neon}) {
				if (!isa_available(isa))
					continue;
				cv::Mat vector;
				ASSERT_TRUE(area_downscale(img, 2, vector, nullptr, isa));
				ASSERT_EQ(cv::norm(vector, scalar, cv::NORM_INF), 0)
					<< cols << " type " << type << " " << to_string(isa);
				EXPECT_EQ(vector.at<uchar>(1, 0), 255);
			}
			++compared;
		}
	EXPECT_EQ(compared, 200);
}

TEST(Downscale, EqualsOpenCvsAreaResizeOnRealFrames)
{
	int frames = 0;
	RowPool pool(3);
	test::for_eval_frames({0, 40}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		// Cut to multiples of 12, so that 2, 3 and 4 divide them; the view starts off
		// the first pixel.
		const cv::Mat whole = bgr(cv::Rect(0, 0, bgr.cols / 12 * 12, bgr.rows / 12 * 12));
		const cv::Mat view =
			bgr(cv::Rect(1, 1, (bgr.cols - 1) / 12 * 12, (bgr.rows - 1) / 12 * 12));
		cv::Mat grey;
		cv::cvtColor(whole, grey, cv::COLOR_BGR2GRAY);
		for (const cv::Mat &img : {whole, grey, view})
			for (int k : {2, 3, 4}) {
				cv::Mat ours, theirs, banded;
				ASSERT_TRUE(area_downscale(img, k, ours));
				ASSERT_TRUE(area_downscale(img, k, banded, &pool));
				EXPECT_EQ(cv::norm(ours, banded, cv::NORM_INF), 0);
				cv::Mat scalar;
				ASSERT_TRUE(area_downscale(img, k, scalar, nullptr, Isa::Scalar));
				EXPECT_EQ(cv::norm(ours, scalar, cv::NORM_INF), 0);
				cv::resize(img, theirs, cv::Size(img.cols / k, img.rows / k), 0, 0,
					   cv::INTER_AREA);
				ASSERT_EQ(ours.size(), theirs.size());
				EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0)
					<< clip << " frame " << index << " factor " << k << " "
					<< img.size();
			}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
}

TEST(AreaResize, ThirdsByHand)
{
	// 3 pixels onto 2 (scale 1.5): the first output covers pixel 0 and half of pixel 1,
	// weights 1/1.5 and 0.5/1.5; the second half of pixel 1 and pixel 2. So
	// 10*2/3 + 20/3 = 13.33 -> 13 and 20/3 + 31*2/3 = 27.33 -> 27. Vertically 2 rows onto 1:
	// a whole factor of rows and a fractional one of columns, the weights' path.
	const cv::Mat src = (cv::Mat_<uchar>(1, 3) << 10, 20, 31);
	AreaResize resize(cv::Size(3, 1));
	cv::Mat dst;
	ASSERT_TRUE(resize.resize(src, cv::Size(2, 1), 0, 0, dst));
	ASSERT_EQ(dst.size(), cv::Size(2, 1));
	EXPECT_EQ(dst.at<uchar>(0, 0), 13);
	EXPECT_EQ(dst.at<uchar>(0, 1), 27);
	// 5 onto 2 (2.5): (0 + 10 + 0.5 * 100) / 2.5 = 24; (0.5 * 100 + 200 + 40) / 2.5 = 116.
	const cv::Mat five = (cv::Mat_<uchar>(1, 5) << 0, 10, 100, 200, 40);
	AreaResize wide(cv::Size(5, 1));
	ASSERT_TRUE(wide.resize(five, cv::Size(2, 1), 0, 0, dst));
	EXPECT_EQ(dst.at<uchar>(0, 0), 24);
	EXPECT_EQ(dst.at<uchar>(0, 1), 116);
}

TEST(AreaResize, EnlargingByHand)
{
	// 2 onto 4 (scale 0.5): output d starts at source floor(d / 2), and the part of its cell
	// past that pixel's edge, (d + 1) - (floor(d / 2) + 1) * 2, is never above 0: each pixel
	// is repeated. One row onto one keeps the rows' weights 2048 and 0.
	AreaResize resize;
	cv::Mat dst;
	ASSERT_TRUE(resize.resize((cv::Mat_<uchar>(1, 2) << 10, 50), cv::Size(4, 1), 0, 0, dst));
	EXPECT_EQ(cv::countNonZero(dst != (cv::Mat_<uchar>(1, 4) << 10, 10, 50, 50)), 0) << dst;
	// 3 onto 4 (scale 0.75): outputs 1 and 2 take 2/3 and 1/3 of the next pixel, in 11-bit
	// weights 683 + 1365 and 1365 + 683: 90 * 1365 / 2048 = 59.99 -> 60 and
	// (90 * 1365 + 180 * 683) / 2048 = 120.01 -> 120; the last is the last pixel.
	ASSERT_TRUE(
		resize.resize((cv::Mat_<uchar>(1, 3) << 0, 90, 180), cv::Size(4, 1), 0, 0, dst));
	EXPECT_EQ(cv::countNonZero(dst != (cv::Mat_<uchar>(1, 4) << 0, 60, 120, 180)), 0) << dst;
	// The same vertically, in colour: each channel alike.
	const cv::Mat column = (cv::Mat_<cv::Vec3b>(3, 1) << cv::Vec3b(0, 1, 2),
				cv::Vec3b(90, 91, 92), cv::Vec3b(180, 181, 182));
	ASSERT_TRUE(resize.resize(column, cv::Size(1, 4), 0, 0, dst));
	ASSERT_EQ(dst.type(), CV_8UC3);
	EXPECT_EQ(dst.at<cv::Vec3b>(1, 0), cv::Vec3b(60, 61, 62));
	EXPECT_EQ(dst.at<cv::Vec3b>(3, 0), cv::Vec3b(180, 181, 182));
}

TEST(AreaResize, GrowsForALargerSourceAndRefusesWhatItCannotDo)
{
	AreaResize resize(cv::Size(10, 10));
	cv::Mat dst;
	// Larger than reserved: it grows, and the output is still the mean (here all 1).
	ASSERT_TRUE(
		resize.resize(cv::Mat(21, 10, CV_8U, cv::Scalar(1)), cv::Size(5, 5), 0, 0, dst));
	EXPECT_EQ(cv::countNonZero(dst == 1), 25);
	// Enlarging, to more than reserved, in colour.
	ASSERT_TRUE(resize.resize(cv::Mat(10, 10, CV_8UC3, cv::Scalar(7, 8, 9)), cv::Size(25, 11),
				  0, 0, dst));
	EXPECT_EQ(dst.size(), cv::Size(25, 11));
	EXPECT_EQ(cv::norm(dst, cv::Mat(11, 25, CV_8UC3, cv::Scalar(7, 8, 9)), cv::NORM_INF), 0);
	EXPECT_FALSE(resize.resize(cv::Mat(10, 10, CV_16UC1), cv::Size(5, 5), 0, 0, dst));
	EXPECT_FALSE(resize.resize(cv::Mat(10, 10, CV_8UC4), cv::Size(5, 5), 0, 0, dst));
	// A whole scale whose sides are not its multiples: OpenCV's block path, not ours.
	dst = cv::Mat();
	EXPECT_FALSE(
		resize.resize(cv::Mat(11, 11, CV_8U, cv::Scalar(1)), cv::Size(), 0.5, 0.5, dst));
	EXPECT_TRUE(dst.empty());
}

TEST(AreaResize, ReusesItsBuffersOnceGrown)
{
	AreaResize resize(cv::Size(120, 90), cv::Size(40, 30), 3);
	cv::Mat dst;
	cv::Mat big(90, 120, CV_8UC3, cv::Scalar(1, 2, 3)), small(20, 15, CV_8UC1, cv::Scalar(4));
	ASSERT_TRUE(resize.resize(big, cv::Size(40, 30), 0, 0, dst));
	const uchar *data = dst.data;
	ASSERT_TRUE(resize.resize(small, cv::Size(40, 30), 0, 0, dst));
	EXPECT_EQ(dst.data, data);
	ASSERT_TRUE(resize.resize(big(cv::Rect(3, 4, 50, 21)), cv::Size(40, 30), 0, 0, dst));
	EXPECT_EQ(dst.data, data);
}

// The detector's patch from crops of every kind: shrunk on both axes, enlarged on both, one of
// each; grey and colour; sizes given and factors given; and whole scales of unequal factors.
TEST(AreaResize, EqualsOpenCvsAreaResizeEnlargingAndInColourOnRealFrames)
{
	int frames = 0, compared = 0, enlarged = 0;
	AreaResize resize;
	cv::RNG rng(23);
	const int trials = test::emulated() ? 36 : 120;
	test::for_eval_frames({0, 40}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat grey;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		for (int trial = 0; trial < trials; ++trial) {
			const cv::Mat &image = trial % 2 ? bgr : grey;
			const int w = rng.uniform(1, std::min(image.cols, 160) + 1);
			const int h = rng.uniform(1, std::min(image.rows, 120) + 1);
			const cv::Rect r(rng.uniform(0, image.cols - w + 1),
					 rng.uniform(0, image.rows - h + 1), w, h);
			const cv::Mat view = image(r);
			cv::Size size;
			double fx = 0, fy = 0;
			switch (trial % 6) {
			case 0:
			case 1:
				size = cv::Size(40, 30);
				break;
			case 2:
			case 3:
				size = cv::Size(rng.uniform(1, 3 * w + 1),
						rng.uniform(1, 3 * h + 1));
				break;
			case 4:
				// whole factors, not the same on both axes
				size = cv::Size(w, h);
				for (int f = 4; f >= 1; --f)
					if (w % f == 0)
						size.width = w / f;
				size.height = h % 2 == 0 ? h / 2 : h;
				break;
			default:
				fx = rng.uniform(0.1, 3.0);
				fy = rng.uniform(0.1, 3.0);
				if (cvRound(w * fx) < 1 || cvRound(h * fy) < 1)
					continue;
			}
			cv::Mat ours, theirs;
			const bool done = resize.resize(view, size, fx, fy, ours);
			cv::resize(view, theirs, size, fx, fy, cv::INTER_AREA);
			if (!done)
				continue; // whole factors off the multiples: only through fx, fy
			ASSERT_EQ(ours.size(), theirs.size());
			ASSERT_EQ(ours.type(), theirs.type());
			ASSERT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0)
				<< clip << " frame " << index << " " << r << " channels "
				<< view.channels() << " onto " << ours.size();
			++compared;
			enlarged += ours.cols > w || ours.rows > h;
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
	EXPECT_GT(compared, frames * trials * 9 / 10);
	EXPECT_GT(enlarged, frames * trials / 4);
}

// OpenCV's pixels, on real frames, for the scales the face stage and the learning stage use:
// sizes given (regions shrunk to a longest side) and factors given (rounded sizes).
TEST(AreaResize, EqualsOpenCvsAreaResizeOnRealFrames)
{
	int frames = 0, compared = 0;
	AreaResize resize(cv::Size(640, 480));
	cv::RNG rng(17);
	test::for_eval_frames({0, 40}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat grey;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		for (int trial = 0; trial < 60; ++trial) {
			const int w = rng.uniform(8, std::min(grey.cols, 640) + 1);
			const int h = rng.uniform(8, std::min(grey.rows, 480) + 1);
			const cv::Rect r(rng.uniform(0, grey.cols - w + 1),
					 rng.uniform(0, grey.rows - h + 1), w, h);
			const cv::Mat view = grey(r);
			cv::Mat ours, theirs;
			bool done;
			if (trial % 2) {
				const double k = rng.uniform(0.05, 1.0);
				done = resize.resize(view, cv::Size(), k, k, ours);
				cv::resize(view, theirs, cv::Size(), k, k, cv::INTER_AREA);
			} else {
				const int longest = rng.uniform(4, std::max(w, h) + 1);
				const double shrink = double(std::max(w, h)) / longest;
				const cv::Size size(std::max(1, cvRound(w / shrink)),
						    std::max(1, cvRound(h / shrink)));
				done = resize.resize(view, size, 0, 0, ours);
				cv::resize(view, theirs, size, 0, 0, cv::INTER_AREA);
			}
			if (!done)
				continue; // whole scales off the multiples, or sizes rounded to 0
			ASSERT_EQ(ours.size(), theirs.size());
			ASSERT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0)
				<< clip << " frame " << index << " " << r << " onto "
				<< ours.size();
			++compared;
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
	EXPECT_GT(compared, frames * 55);
}
