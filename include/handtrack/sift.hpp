// SIFT keypoints and descriptors (Lowe 2004) with cv::SIFT's parameterisation and conventions
// (OpenCV 4.6), for the learning stage, without heap traffic: cv::SIFT builds its pyramids,
// keypoint lists and sample buffers anew on every call (about 200 allocations a region); here
// every buffer is sized once, at construction, for the largest image it will be given, and a
// call allocates nothing (but the first on a keypoint vector shorter than capacity()).
//
// The same scale space as cv::SIFT: the image doubled (octave -1) by bilinear interpolation
// from an assumed blur of 0.5, sigma 1.6, octave_layers + 3 Gaussian images and
// octave_layers + 2 differences per octave, OpenCV's octave count, each octave started from
// the image of twice the base sigma subsampled by 2. Extrema over 3x3x3 differences above
// floor(0.5 * contrast / layers * 255), 5 px from the border, refined to sub-pixel (Lowe
// 2004 section 4, up to 5 steps), rejected for low contrast (|D(x)| * layers < contrast) and
// on edges (tr^2 / det >= (r + 1)^2 / r, section 4.1); one keypoint per orientation peak of
// 80 % of the maximum (section 5); 4x4x8 descriptors (section 6) scaled to 0..255 and
// rounded, as cv::SIFT stores them in CV_32F. Keypoints are reported as cv::SIFT reports
// them (pt and size in the input's pixels, octave packed with the layer and its offset) and
// in its order (x, then y, then larger size first).
//
// Not bit-exact with cv::SIFT (its float filters round differently per instruction set, and
// its gradient angles come from cv::fastAtan2, about 0.3 degrees off, where these use a
// polynomial within 0.001 degrees: peak angles differ by up to about a degree). On the eval
// clips' hand regions and whole frames, 99.9 % of the keypoints match both ways within
// 0.5 px, 5 % in size and 5 degrees, with the same octave and layer, responses within
// 1e-4, descriptors 0.2 apart on average (of a norm of 512), and 42 of 43 regions' lists in
// the same order (tests/sift_test.cpp). The Gaussian windows are products of per-axis
// exponentials. With max_features, the strongest are returned in the sorted order (cv::SIFT
// leaves them in nth_element's).
//
// Input: a grey CV_8UC1 image (a view into a larger Mat works) no larger than max_image.
// Output: keypoints, and descriptors as rows of a buffer the object owns (the next call
// overwrites them). State: one octave's Gaussian and difference images at a time (the
// doubled first octave's size: 2 max_image, 9 float planes with 3 layers, 3.7 MB for
// 160x160, of which only what the largest image given so far covers is resident), the
// keypoint and descriptor buffers (capacity() rows, 0.95 MB by default).
// Cost: 3.4 ms for a 160x160 region here, 0.76 to 0.87 of cv::SIFT's at one thread
// (bench/sift_bench.cpp, docs/results/performance.md): a third the Gaussian blurs, a
// quarter the descriptors. Single-threaded and deterministic: the AVX2 builds of its loops
// give the same results as the plain ones. One object is not safe to use from two threads.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

namespace handtrack
{

struct SiftParams {
	int max_features = 0; // keep the strongest this many (0 = all, up to the capacity)
	int octave_layers = 3;
	double contrast_threshold = 0.04;
	double edge_threshold = 10;
	double sigma = 1.6;
	// The keypoint capacity (0 = default_capacity(max_image)). A call that finds more
	// keeps the strongest by response, as cv::KeyPointsFilter::retainBest, and counts the
	// rest in dropped().
	int max_keypoints = 0;
};

class Sift
{
public:
	Sift(const SiftParams &params, cv::Size max_image);

	// The keypoints and descriptors of grey, as cv::SIFT::detectAndCompute. descriptors
	// becomes a header on the first keypoints.size() rows (128 CV_32F each) of the
	// object's buffer. Returns the keypoint count, or -1 (keypoints cleared, descriptors
	// empty, nothing allocated) when grey is not CV_8UC1 or is larger than max_image.
	int detect_and_compute(const cv::Mat &grey, std::vector<cv::KeyPoint> &keypoints,
			       cv::Mat &descriptors);

	int capacity() const { return capacity_; }
	cv::Size max_image() const { return max_image_; }
	// Keypoints the last call found beyond the capacity (it kept the strongest).
	long dropped() const { return dropped_; }

	// The default capacity: one keypoint per 16 pixels of max_image, plus 256 (1856 for
	// 160x160). Not a hard bound (nothing caps the extrema of an adversarial image), but
	// 6 times what real hand regions give (tests/sift_test.cpp: at most 0.0093 a pixel)
	// and 3 times smoothed noise's (549 for 160x160 at sigma 2).
	static int default_capacity(cv::Size max_image);

private:
	struct Kernel {
		int radius = 0;
		std::vector<float> taps; // taps[0] the centre, taps[j] at +-j
	};
	struct Peak {
		int octave, layer, r, c;
		float xc, xr, xi, contrast;
	};

	void blur(const float *src, float *dst, int w, int h, const Kernel &k,
		  float *dog = nullptr);
	bool refine(int w, int h, Peak &p) const;
	float orientation_histogram(const float *img, int w, int h, int x, int y, int radius,
				    float weight_sigma);
	void descriptor(const float *img, int w, int h, cv::Point2f pt, float angle, float scale,
			float *out);
	void emit(const Peak &p, int w, int h);
	void finish(std::vector<cv::KeyPoint> &keypoints);

	SiftParams params_;
	cv::Size max_image_;
	int capacity_ = 0;
	int layers_ = 3;
	Kernel base_kernel_;
	std::vector<Kernel> kernels_; // kernels_[i] blurs Gaussian image i - 1 into i

	struct Free {
		void operator()(float *p) const { std::free(p); }
	};
	using Plane = std::unique_ptr<float[], Free>;
	// One octave's Gaussian images 1..layers (0: scratch) and differences, each sized for
	// the doubled input.
	std::vector<Plane> gauss_, dog_;
	std::vector<float> tmp_, row_, column_row_, doubled_rows_;
	std::vector<const float *> lines_;  // a column pass's rows
	std::vector<std::uint8_t> flags_;   // one row's candidate extrema
	std::vector<std::uint8_t> emitted_; // bits: refined (layer, r, c) already emitted

	// Gradient samples of one keypoint's orientation histogram or descriptor.
	std::vector<float> sx_, sy_, sw_, srow_, scol_, sori_, smag_, axis_w_, axis_full_;
	std::vector<float> sweights_; // 8 trilinear weights per descriptor sample
	std::vector<int> sindex_;
	std::vector<float> hist_, ohist_, orient_hist_;

	std::vector<cv::KeyPoint> *out_ = nullptr;
	cv::Mat descriptors_; // capacity x 128 CV_32F
	std::vector<std::uint8_t> visited_;
	std::vector<float> row_tmp_;
	int weakest_ = -1;
	long dropped_ = 0;
};

} // namespace handtrack
