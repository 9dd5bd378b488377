#include "handtrack/downscale.hpp"

#include <opencv2/core/hal/intrin.hpp>

#if CV_SIMD
#define HANDTRACK_HALVE_NS baseline
#include "simd/halve_kernel.hpp"
#undef HANDTRACK_HALVE_NS
#endif

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

namespace handtrack
{

#if defined(HANDTRACK_HALVE_AVX2)
namespace simd
{
int halve_row_avx2(const unsigned char *top, const unsigned char *bottom, unsigned char *out,
		   int cols, int channels); // src/simd/halve_avx2.cpp
} // namespace simd
#endif

namespace
{

// Whole factors fx by fy but 2 by 2 (halve, below).
template <int Channels>
void block_mean(const cv::Mat &src, int fx, int fy, cv::Mat &dst, int begin, int end)
{
	const int area = fx * fy;
	const int cols = dst.cols; // a local: byte stores could alias dst's fields
	for (int y = begin; y < end; ++y) {
		uchar *out = dst.ptr<uchar>(y);
		for (int x = 0; x < cols; ++x)
			for (int c = 0; c < Channels; ++c) {
				int sum = 0;
				for (int dy = 0; dy < fy; ++dy) {
					const uchar *in =
						src.ptr<uchar>(y * fy + dy) + x * fx * Channels + c;
					for (int dx = 0; dx < fx; ++dx)
						sum += in[dx * Channels];
				}
				// INTER_AREA's rounding but at 2 by 2: the float mean, half to
				// even.
				out[x * Channels + c] =
					cv::saturate_cast<uchar>(float(sum) * (1.f / float(area)));
			}
	}
}

// One row pair's factor-2 vectors for isa (the first column left to the scalar loop):
// AVX2's kernel where the build and CPU have it, the baseline's (SSE2, NEON on arm64)
// otherwise, none for Isa::Scalar or where the baseline has no vectors (32-bit ARM).
int halve_row_vector(const uchar *top, const uchar *bottom, uchar *out, int cols, int channels,
		     Isa isa)
{
	if (isa == Isa::Scalar)
		return 0;
#if defined(HANDTRACK_HALVE_AVX2)
	if (isa == Isa::Avx2)
		return simd::halve_row_avx2(top, bottom, out, cols, channels);
#endif
#if CV_SIMD
	return simd::baseline::halve_row(top, bottom, out, cols, channels);
#else
	(void)top, (void)bottom, (void)out, (void)cols, (void)channels;
	return 0;
#endif
}

// Factor 2, rows [begin, end): vectors where the build has them, then the scalar loop, halves
// rounded up as INTER_AREA's own vector path for factor 2 rounds them.
template <int Channels> void halve(const cv::Mat &src, cv::Mat &dst, int begin, int end, Isa isa)
{
	const int cols = dst.cols;
	for (int y = begin; y < end; ++y) {
		const uchar *top = src.ptr<uchar>(2 * y), *bottom = src.ptr<uchar>(2 * y + 1);
		uchar *out = dst.ptr<uchar>(y);
		int x = halve_row_vector(top, bottom, out, cols, Channels, isa);
		for (; x < cols; ++x)
			for (int c = 0; c < Channels; ++c) {
				const int i = 2 * x * Channels + c;
				out[x * Channels + c] =
					uchar((top[i] + top[i + Channels] + bottom[i] +
					       bottom[i + Channels] + 2) >>
					      2);
			}
	}
}

// dst: src's block means, fx by fy pixels, src's sides their multiples.
void area_block_mean(const cv::Mat &src, int fx, int fy, cv::Mat &dst)
{
	const bool colour = src.channels() == 3;
	if (fx == 2 && fy == 2)
		colour ? halve<3>(src, dst, 0, dst.rows, best_isa())
		       : halve<1>(src, dst, 0, dst.rows, best_isa());
	else
		colour ? block_mean<3>(src, fx, fy, dst, 0, dst.rows)
		       : block_mean<1>(src, fx, fy, dst, 0, dst.rows);
}

} // namespace

bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst, RowPool *pool, Isa isa)
{
	if ((src.type() != CV_8UC1 && src.type() != CV_8UC3) || factor < 1 || factor > 64 ||
	    src.cols < factor || src.rows < factor || src.cols % factor || src.rows % factor)
		return false;
	dst.create(src.rows / factor, src.cols / factor, src.type());
	const bool colour = src.channels() == 3;
	auto body = [&](int, int begin, int end) {
		if (factor == 2)
			colour ? halve<3>(src, dst, begin, end, isa)
			       : halve<1>(src, dst, begin, end, isa);
		else
			colour ? block_mean<3>(src, factor, factor, dst, begin, end)
			       : block_mean<1>(src, factor, factor, dst, begin, end);
	};
	if (pool)
		pool->run(dst.rows, body);
	else
		body(0, 0, dst.rows);
	return true;
}

int whole_factor(cv::Size from, int to_width)
{
	if (to_width <= 0 || from.width % to_width != 0)
		return 0;
	const int k = from.width / to_width;
	return from.height % k == 0 ? k : 0;
}

AreaResize::AreaResize(cv::Size max_src, cv::Size max_dst, int channels)
{
	reserve(max_src, max_dst, channels);
}

void AreaResize::reserve(cv::Size max_src, cv::Size max_dst, int channels)
{
	max_src_ = cv::Size(std::max({max_src.width, max_src_.width, 1}),
			    std::max({max_src.height, max_src_.height, 1}));
	max_dst_ = cv::Size(std::max({max_dst.width, max_dst_.width, 1}),
			    std::max({max_dst.height, max_dst_.height, 1}));
	channels_ = std::max(channels_, channels == 3 ? 3 : 1);
	const size_t src_w = size_t(max_src_.width), src_h = size_t(max_src_.height);
	const size_t dst_w = size_t(max_dst_.width), dst_h = size_t(max_dst_.height);
	const size_t cn = size_t(channels_);
	// Shrinking: at most two entries per source index plus one per destination index.
	x_.resize(3 * src_w + 2);
	y_.resize(3 * src_h + 2);
	tap_from_.resize(x_.size());
	tap_alpha_.resize(x_.size());
	tap_end_.resize(src_w);
	row_.resize(src_w * cn);
	sum_.resize(src_w * cn);
	column_.resize(dst_w);
	column_weight_.resize(2 * dst_w);
	line_.resize(dst_h);
	line_weight_.resize(2 * dst_h);
	taps_.resize(2 * dst_w * cn);
	out_.create(std::max(max_src_.height, max_dst_.height),
		    std::max(max_src_.width, max_dst_.width), CV_MAKETYPE(CV_8U, channels_));
}

int AreaResize::weights(int src_size, int dst_size, double scale, Weight *out)
{
	int k = 0;
	for (int d = 0; d < dst_size; ++d) {
		const double start = d * scale, end = start + scale;
		const double cell = std::min(scale, src_size - start);
		int first = int(std::ceil(start)), last = int(std::floor(end));
		last = std::min(last, src_size - 1);
		first = std::min(first, last);
		// The 1e-3 is OpenCV's: slivers thinner than that are left out.
		if (first - start > 1e-3)
			out[k++] = {d, first - 1, float((first - start) / cell)};
		for (int s = first; s < last; ++s)
			out[k++] = {d, s, float(1.0 / cell)};
		if (end - last > 1e-3)
			out[k++] = {d, last,
				    float(std::min(std::min(end - last, 1.0), cell) / cell)};
	}
	return k;
}

template <int Channels> void AreaResize::shrink_row(const uchar *in, int width, float *row) const
{
	// A destination's taps are consecutive, in source order: its sum is 0 plus their
	// products in that order, as adding each into the row would give, but kept in registers.
	const int *from = tap_from_.data(), *end = tap_end_.data();
	const float *alpha = tap_alpha_.data();
	int k = 0;
	for (int d = 0; d < width; ++d) {
		float acc[Channels] = {};
		for (const int e = end[d]; k < e; ++k) {
			const uchar *p = in + from[k];
			for (int c = 0; c < Channels; ++c)
				acc[c] += p[c] * alpha[k];
		}
		for (int c = 0; c < Channels; ++c)
			row[d * Channels + c] = acc[c];
	}
}

void AreaResize::shrink(const cv::Mat &src, cv::Mat &dst, double scale_x, double scale_y)
{
	const int cn = src.channels();
	const int nx = weights(src.cols, dst.cols, scale_x, x_.data());
	const int ny = weights(src.rows, dst.rows, scale_y, y_.data());
	const int cols = dst.cols * cn;
	// The horizontal taps as the row loop reads them: source offsets, weights, and where
	// each destination's run ends (every destination index has one, possibly empty).
	for (int k = 0, d = 0; d < dst.cols; ++d) {
		for (; k < nx && x_[size_t(k)].to == d; ++k) {
			tap_from_[size_t(k)] = x_[size_t(k)].from * cn;
			tap_alpha_[size_t(k)] = x_[size_t(k)].alpha;
		}
		tap_end_[size_t(d)] = k;
	}
	float *row = row_.data(), *sum = sum_.data();
	std::fill(sum, sum + cols, 0.0f);
	int current = y_[0].to;
	auto flush = [&](int y, float beta, const float *next) {
		uchar *out = dst.ptr<uchar>(y);
		for (int x = 0; x < cols; ++x) {
			out[x] = cv::saturate_cast<uchar>(sum[x]);
			sum[x] = next ? beta * next[x] : 0.0f;
		}
	};
	for (int j = 0; j < ny; ++j) {
		const Weight &w = y_[size_t(j)];
		const uchar *in = src.ptr<uchar>(w.from);
		if (cn == 1)
			shrink_row<1>(in, dst.cols, row);
		else
			shrink_row<3>(in, dst.cols, row);
		const float beta = w.alpha;
		if (w.to != current) {
			flush(current, beta, row);
			current = w.to;
		} else {
			for (int x = 0; x < cols; ++x)
				sum[x] += beta * row[x];
		}
	}
	flush(current, 0.0f, nullptr);
}

namespace
{

constexpr int kCoefficientBits = 11; // OpenCV's INTER_RESIZE_COEF_BITS
constexpr int kCoefficientOne = 1 << kCoefficientBits;

// OpenCV's source index and weights for destination index d of an axis enlarged (or mixed
// with an enlarged one) under INTER_AREA: the weight of the next source pixel is the part of
// the destination cell past the current one's right edge.
void area_bilinear_tap(int d, double scale, double inv_scale, int &s, float &f)
{
	s = cvFloor(d * scale);
	f = float((d + 1) - (s + 1) * inv_scale);
	f = f <= 0 ? 0.0f : f - float(cvFloor(f));
}

void fixed_weights(float f, short *out)
{
	out[0] = cv::saturate_cast<short>((1.0f - f) * kCoefficientOne);
	out[1] = cv::saturate_cast<short>(f * kCoefficientOne);
}

} // namespace

void AreaResize::enlarge_row(const uchar *in, int cn, int width, int limit, int *out) const
{
	for (int d = 0; d < width; ++d) {
		const uchar *p = in + column_[size_t(d)] * cn;
		int *o = out + d * cn;
		if (d < limit) {
			const int a0 = column_weight_[size_t(2 * d)],
				  a1 = column_weight_[size_t(2 * d + 1)];
			for (int c = 0; c < cn; ++c)
				o[c] = p[c] * a0 + p[c + cn] * a1;
		} else {
			for (int c = 0; c < cn; ++c)
				o[c] = p[c] * kCoefficientOne;
		}
	}
}

void AreaResize::enlarge(const cv::Mat &src, cv::Mat &dst, double scale_x, double scale_y,
			 double inv_x, double inv_y)
{
	const int cn = src.channels(), width = dst.cols, elements = width * cn;
	int limit = width; // the first column whose right neighbour is off the image
	for (int d = 0; d < width; ++d) {
		int s;
		float f;
		area_bilinear_tap(d, scale_x, inv_x, s, f);
		if (s + 1 >= src.cols) {
			limit = std::min(limit, d);
			if (s >= src.cols - 1) {
				f = 0.0f;
				s = src.cols - 1;
			}
		}
		column_[size_t(d)] = s;
		fixed_weights(f, &column_weight_[size_t(2 * d)]);
	}
	// Rows have no such edge case: OpenCV clamps the row indices instead, and keeps the
	// weights.
	for (int d = 0; d < dst.rows; ++d) {
		float f;
		area_bilinear_tap(d, scale_y, inv_y, line_[size_t(d)], f);
		fixed_weights(f, &line_weight_[size_t(2 * d)]);
	}
	int *upper = taps_.data(), *lower = upper + elements;
	int have_upper = -1, have_lower = -1; // the source rows upper and lower hold
	for (int y = 0; y < dst.rows; ++y) {
		const int r0 = std::min(line_[size_t(y)], src.rows - 1);
		const int r1 = std::min(line_[size_t(y)] + 1, src.rows - 1);
		if (r0 == have_lower) {
			std::swap(upper, lower);
			std::swap(have_upper, have_lower);
		}
		if (r0 != have_upper) {
			enlarge_row(src.ptr<uchar>(r0), cn, width, limit, upper);
			have_upper = r0;
		}
		if (r1 != have_lower) {
			enlarge_row(src.ptr<uchar>(r1), cn, width, limit, lower);
			have_lower = r1;
		}
		const int b0 = line_weight_[size_t(2 * y)], b1 = line_weight_[size_t(2 * y + 1)];
		uchar *out = dst.ptr<uchar>(y);
		// OpenCV's rounding, in its vector loop and its scalar tail alike: each sum cut to
		// 16 bits, multiplied keeping the high half, then 2 more bits rounded off.
		for (int x = 0; x < elements; ++x) {
			const int p = (cv::saturate_cast<short>(upper[x] >> 4) * b0) >> 16;
			const int q = (cv::saturate_cast<short>(lower[x] >> 4) * b1) >> 16;
			out[x] = cv::saturate_cast<uchar>((p + q + 2) >> 2);
		}
	}
}

bool AreaResize::resize(const cv::Mat &src, cv::Size dsize, double fx, double fy, cv::Mat &dst)
{
	if ((src.type() != CV_8UC1 && src.type() != CV_8UC3) || src.empty())
		return false;
	// cv::resize's scales: from fx, fy with the size rounded, or from the sizes.
	double inv_x = fx, inv_y = fy;
	if (dsize.empty()) {
		if (fx <= 0 || fy <= 0)
			return false;
		dsize = cv::Size(cv::saturate_cast<int>(src.cols * fx),
				 cv::saturate_cast<int>(src.rows * fy));
	} else {
		inv_x = double(dsize.width) / src.cols;
		inv_y = double(dsize.height) / src.rows;
	}
	if (dsize.width < 1 || dsize.height < 1)
		return false;
	const double scale_x = 1.0 / inv_x, scale_y = 1.0 / inv_y;
	const int whole_x = cv::saturate_cast<int>(scale_x),
		  whole_y = cv::saturate_cast<int>(scale_y);
	const bool whole = std::abs(scale_x - whole_x) < DBL_EPSILON &&
			   std::abs(scale_y - whole_y) < DBL_EPSILON;
	const bool shrinking = scale_x >= 1.0 && scale_y >= 1.0;
	if (shrinking && whole &&
	    (src.cols != whole_x * dsize.width || src.rows != whole_y * dsize.height))
		return false;
	if (src.cols > max_src_.width || src.rows > max_src_.height ||
	    dsize.width > max_dst_.width || dsize.height > max_dst_.height ||
	    src.channels() > channels_)
		reserve(src.size(), dsize, src.channels());
	dst = cv::Mat(dsize, src.type(), out_.data, out_.step);
	if (dsize == src.size())
		src.copyTo(dst);
	else if (shrinking && whole)
		area_block_mean(src, whole_x, whole_y, dst);
	else if (shrinking)
		shrink(src, dst, scale_x, scale_y);
	else
		enlarge(src, dst, scale_x, scale_y, inv_x, inv_y);
	return true;
}

} // namespace handtrack
