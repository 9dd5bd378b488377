#include "handtrack/downscale.hpp"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

namespace handtrack
{

namespace
{

// Any factor but 2 (halve, below).
template <int Channels> void downscale(const cv::Mat &src, int f, cv::Mat &dst, int begin, int end)
{
	const int area = f * f;
	const int cols = dst.cols; // a local: byte stores could alias dst's fields
	for (int y = begin; y < end; ++y) {
		uchar *out = dst.ptr<uchar>(y);
		for (int x = 0; x < cols; ++x)
			for (int c = 0; c < Channels; ++c) {
				int sum = 0;
				for (int dy = 0; dy < f; ++dy) {
					const uchar *in =
						src.ptr<uchar>(y * f + dy) + x * f * Channels + c;
					for (int dx = 0; dx < f; ++dx)
						sum += in[dx * Channels];
				}
				// INTER_AREA's rounding beyond factor 2: the float mean, half to
				// even.
				out[x * Channels + c] =
					cv::saturate_cast<uchar>(float(sum) * (1.f / float(area)));
			}
	}
}

#if CV_SIMD
// Factor 2 with the baseline's universal intrinsics (SSE2, NEON on arm64), exactly the scalar
// (sum + 2) >> 2: a pixel pair read as one 16-bit lane gives the even pixel in its low byte
// and the odd one in its high byte, so the pair sums need no shuffle. Returns the first
// output column left to the scalar loop.
int halve_row_vector(const uchar *top, const uchar *bottom, uchar *out, int cols, int channels)
{
	using namespace cv;
	constexpr int lanes = v_uint8::nlanes; // outputs per channel per step
	const v_uint16 low = vx_setall_u16(0xff), two = vx_setall_u16(2);
	// The four pixels of lanes / 2 output values from two vectors of pixel pairs a row.
	auto half = [&](const v_uint8 &a, const v_uint8 &b) {
		const v_uint16 p = v_reinterpret_as_u16(a), q = v_reinterpret_as_u16(b);
		const v_uint16 sum = (p & low) + (p >> 8) + (q & low) + (q >> 8);
		return (sum + two) >> 2;
	};
	auto means = [&](const v_uint8 &a0, const v_uint8 &a1, const v_uint8 &b0,
			 const v_uint8 &b1) { return v_pack(half(a0, b0), half(a1, b1)); };
	int x = 0;
	if (channels == 1) {
		for (; x <= cols - lanes; x += lanes) {
			const uchar *t = top + 2 * x, *b = bottom + 2 * x;
			v_store(out + x, means(vx_load(t), vx_load(t + lanes), vx_load(b),
					       vx_load(b + lanes)));
		}
	} else {
		for (; x <= cols - lanes; x += lanes) {
			const uchar *t = top + 6 * x, *b = bottom + 6 * x;
			v_uint8 tb0, tg0, tr0, tb1, tg1, tr1, bb0, bg0, br0, bb1, bg1, br1;
			v_load_deinterleave(t, tb0, tg0, tr0);
			v_load_deinterleave(t + 3 * lanes, tb1, tg1, tr1);
			v_load_deinterleave(b, bb0, bg0, br0);
			v_load_deinterleave(b + 3 * lanes, bb1, bg1, br1);
			v_store_interleave(out + 3 * x, means(tb0, tb1, bb0, bb1),
					   means(tg0, tg1, bg0, bg1), means(tr0, tr1, br0, br1));
		}
	}
	return x;
}
#endif

// Factor 2, rows [begin, end): vectors where the build has them, then the scalar loop, halves
// rounded up as INTER_AREA's own vector path for factor 2 rounds them.
template <int Channels>
void halve(const cv::Mat &src, cv::Mat &dst, int begin, int end, bool scalar_only)
{
	const int cols = dst.cols;
	for (int y = begin; y < end; ++y) {
		const uchar *top = src.ptr<uchar>(2 * y), *bottom = src.ptr<uchar>(2 * y + 1);
		uchar *out = dst.ptr<uchar>(y);
		int x = 0;
#if CV_SIMD
		if (!scalar_only)
			x = halve_row_vector(top, bottom, out, cols, Channels);
#endif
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

} // namespace

bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst, RowPool *pool, bool scalar_only)
{
	if ((src.type() != CV_8UC1 && src.type() != CV_8UC3) || factor < 1 || factor > 64 ||
	    src.cols < factor || src.rows < factor || src.cols % factor || src.rows % factor)
		return false;
	dst.create(src.rows / factor, src.cols / factor, src.type());
	const bool colour = src.channels() == 3;
	auto body = [&](int, int begin, int end) {
		if (factor == 2)
			colour ? halve<3>(src, dst, begin, end, scalar_only)
			       : halve<1>(src, dst, begin, end, scalar_only);
		else
			colour ? downscale<3>(src, factor, dst, begin, end)
			       : downscale<1>(src, factor, dst, begin, end);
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

AreaResize::AreaResize(cv::Size max_src)
{
	reserve(max_src);
}

void AreaResize::reserve(cv::Size max_src)
{
	max_src_ = cv::Size(std::max(max_src.width, 1), std::max(max_src.height, 1));
	// At most two entries per source index plus one per destination index, each axis.
	x_.resize(size_t(3 * max_src_.width + 2));
	y_.resize(size_t(3 * max_src_.height + 2));
	row_.resize(size_t(max_src_.width));
	sum_.resize(size_t(max_src_.width));
	out_.create(max_src_, CV_8UC1);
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

bool AreaResize::resize(const cv::Mat &src, cv::Size dsize, double fx, double fy, cv::Mat &dst)
{
	if (src.type() != CV_8UC1 || src.empty())
		return false;
	if (src.cols > max_src_.width || src.rows > max_src_.height)
		reserve(cv::Size(std::max(src.cols, max_src_.width),
				 std::max(src.rows, max_src_.height)));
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
	if (dsize.width < 1 || dsize.height < 1 || dsize.width > src.cols ||
	    dsize.height > src.rows)
		return false;
	dst = out_(cv::Rect(cv::Point(), dsize));
	if (dsize == src.size()) {
		src.copyTo(dst);
		return true;
	}
	const double scale_x = 1.0 / inv_x, scale_y = 1.0 / inv_y;
	if (scale_x < 1.0 || scale_y < 1.0)
		return false;
	const int whole_x = cv::saturate_cast<int>(scale_x),
		  whole_y = cv::saturate_cast<int>(scale_y);
	if (std::abs(scale_x - whole_x) < DBL_EPSILON &&
	    std::abs(scale_y - whole_y) < DBL_EPSILON) {
		if (whole_x != whole_y || !area_downscale(src, whole_x, dst)) {
			dst = cv::Mat();
			return false;
		}
		return true;
	}
	const int nx = weights(src.cols, dsize.width, scale_x, x_.data());
	const int ny = weights(src.rows, dsize.height, scale_y, y_.data());
	const int cols = dsize.width;
	float *row = row_.data(), *sum = sum_.data();
	std::fill(sum, sum + cols, 0.0f);
	int current = y_[0].to;
	for (int j = 0; j < ny; ++j) {
		const Weight &w = y_[size_t(j)];
		const uchar *in = src.ptr<uchar>(w.from);
		std::fill(row, row + cols, 0.0f);
		for (int k = 0; k < nx; ++k)
			row[x_[size_t(k)].to] += in[x_[size_t(k)].from] * x_[size_t(k)].alpha;
		const float beta = w.alpha;
		if (w.to != current) {
			uchar *out = dst.ptr<uchar>(current);
			for (int x = 0; x < cols; ++x) {
				out[x] = cv::saturate_cast<uchar>(sum[x]);
				sum[x] = beta * row[x];
			}
			current = w.to;
		} else {
			for (int x = 0; x < cols; ++x)
				sum[x] += beta * row[x];
		}
	}
	uchar *out = dst.ptr<uchar>(current);
	for (int x = 0; x < cols; ++x)
		out[x] = cv::saturate_cast<uchar>(sum[x]);
	return true;
}

} // namespace handtrack
