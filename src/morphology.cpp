#include "handtrack/morphology.hpp"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>

namespace handtrack
{

namespace
{

template <bool Max> std::uint8_t extreme(std::uint8_t a, std::uint8_t b)
{
	return Max ? std::max(a, b) : std::min(a, b);
}

// The value that never wins: outside the image a dilation sees 0, an erosion 255.
template <bool Max> constexpr std::uint8_t neutral()
{
	return Max ? 0 : 255;
}

// out[x] = the extreme of out[x] and in[x], x < n. With the baseline's universal intrinsics
// (SSE2, NEON on arm64): an exact operation, so any lane width gives the same bytes.
template <bool Max> void combine(std::uint8_t *out, const std::uint8_t *in, int n)
{
	int x = 0;
#if CV_SIMD
	for (; x <= n - cv::v_uint8::nlanes; x += cv::v_uint8::nlanes) {
		const cv::v_uint8 a = cv::vx_load(out + x), b = cv::vx_load(in + x);
		cv::v_store(out + x, Max ? cv::v_max(a, b) : cv::v_min(a, b));
	}
#endif
	for (; x < n; ++x)
		out[x] = extreme<Max>(out[x], in[x]);
}

} // namespace

Morphology::Morphology(const cv::Mat &element)
{
	if (element.empty() || element.type() != CV_8UC1)
		return;
	const cv::Point anchor(element.cols / 2, element.rows / 2);
	for (int y = 0; y < element.rows; ++y) {
		const std::uint8_t *e = element.ptr<std::uint8_t>(y);
		int first = -1, last = -1, runs = 0;
		for (int x = 0; x < element.cols; ++x) {
			if (e[x] == 0)
				continue;
			if (last != x - 1 || first < 0)
				++runs;
			if (first < 0)
				first = x;
			last = x;
		}
		if (runs > 1) {
			runs_.clear();
			return;
		}
		if (runs == 1)
			runs_.push_back({y - anchor.y, first - anchor.x, last - anchor.x});
	}
	for (const Run &r : runs_) {
		min_x0_ = std::min(min_x0_, r.x0);
		max_x1_ = std::max(max_x1_, r.x1);
		narrow_ = narrow_ && r.x1 - r.x0 + 1 <= kDirectWidth;
	}
	int taps = 0;
	for (const Run &r : runs_)
		taps += r.x1 - r.x0 + 1;
	taps_.resize(size_t(taps));
	tap_offsets_.resize(size_t(taps));
}

// out[x] = the extreme of out[x] and row[x + run.x0 .. x + run.x1], pixels outside the row
// excluded.
template <bool Max>
void Morphology::row_extreme(const std::uint8_t *row, int width, const Run &run, std::uint8_t *out)
{
	const int k = run.x1 - run.x0 + 1;
	if (k <= kDirectWidth) {
		// Narrow runs (the closings the tracker uses are 3 wide): one vector pass per
		// column of the run, over the part of the row it keeps inside the image.
		for (int t = run.x0; t <= run.x1; ++t) {
			const int lo = std::max(0, -t), hi = std::min(width, width - t);
			if (hi > lo)
				combine<Max>(out + lo, row + lo + t, hi - lo);
		}
		return;
	}
	const int length = width + k - 1; // p[j] = row[j + x0]
	std::uint8_t *p = padded_.data();
	// The row's part inside the image, and the neutral value either side of it.
	const int from = std::clamp(-run.x0, 0, length),
		  to = std::clamp(width - run.x0, from, length);
	std::fill(p, p + from, neutral<Max>());
	std::copy(row + from + run.x0, row + to + run.x0, p + from);
	std::fill(p + to, p + length, neutral<Max>());
	// Within blocks of k: running extremes from each block's start and from its end; any
	// window of k spans at most two blocks, so it is the suffix of one and the prefix of the
	// next.
	std::uint8_t *g = prefix_.data(), *h = suffix_.data();
	for (int b = 0; b < length; b += k) {
		const int e = std::min(b + k, length);
		g[b] = p[b];
		for (int j = b + 1; j < e; ++j)
			g[j] = extreme<Max>(g[j - 1], p[j]);
		h[e - 1] = p[e - 1];
		for (int j = e - 2; j >= b; --j)
			h[j] = extreme<Max>(h[j + 1], p[j]);
	}
	for (int x = 0; x < width; ++x)
		out[x] = extreme<Max>(out[x], extreme<Max>(h[x], g[x + k - 1]));
}

template <bool Max> void Morphology::apply(const cv::Mat &src, cv::Mat &dst)
{
	CV_Assert(src.type() == CV_8UC1);
	const int width = src.cols;
	const std::size_t row_bytes = std::size_t(width + max_x1_ - min_x0_ + 1);
	if (padded_.size() < row_bytes) {
		padded_.resize(row_bytes);
		prefix_.resize(row_bytes);
		suffix_.resize(row_bytes);
	}
	dst.create(src.size(), CV_8UC1);
	// A dst that shares src's pixels (the same image, or a view of it) is written through
	// result_: src's rows are still being read.
	const bool overlap = dst.datastart < src.dataend && src.datastart < dst.dataend;
	cv::Mat &out = overlap ? result_ : dst;
	if (overlap)
		result_.create(src.size(), CV_8UC1);
	if (narrow_)
		apply_narrow<Max>(src, out);
	else
		apply_wide<Max>(src, out);
	if (overlap)
		result_.copyTo(dst);
}

template <bool Max> void Morphology::apply_narrow(const cv::Mat &src, cv::Mat &dst)
{
	const int width = src.cols;
	// Columns whose every window lies inside the row: no bounds to check there.
	const int inner_begin = std::min(width, -min_x0_), inner_end = std::max(0, width - max_x1_);
	for (int y = 0; y < src.rows; ++y) {
		// The element's pixels for this output row, as pointers at column 0: taps_[j] + x
		// is a source pixel of x's window.
		int taps = 0;
		for (const Run &run : runs_) {
			const int sy = y + run.dy;
			if (sy < 0 || sy >= src.rows)
				continue;
			const std::uint8_t *row = src.ptr<std::uint8_t>(sy);
			for (int t = run.x0; t <= run.x1; ++t) {
				taps_[size_t(taps)] = row + t;
				tap_offsets_[size_t(taps++)] = t;
			}
		}
		std::uint8_t *out = dst.ptr<std::uint8_t>(y);
		auto one = [&](int x) {
			std::uint8_t m = neutral<Max>();
			for (int j = 0; j < taps; ++j) {
				const int t = tap_offsets_[size_t(j)];
				if (x + t >= 0 && x + t < width)
					m = extreme<Max>(m, taps_[size_t(j)][x]);
			}
			out[x] = m;
		};
		int x = 0;
		for (; x < inner_begin; ++x)
			one(x);
#if CV_SIMD
		// Chunks of windows at once, one vector load per tap; the last chunk is moved back
		// to end at inner_end, overlapping the one before (dst is apart from src, so pixels
		// written twice get the same value).
		constexpr int lanes = cv::v_uint8::nlanes;
		const cv::v_uint8 start = cv::vx_setall_u8(neutral<Max>());
		auto extreme_v = [](const cv::v_uint8 &a, const cv::v_uint8 &b) {
			return Max ? cv::v_max(a, b) : cv::v_min(a, b);
		};
		// Four chunks a step, so that each tap's pointer is read once for four loads.
		for (; x <= inner_end - 4 * lanes; x += 4 * lanes) {
			cv::v_uint8 m0 = start, m1 = start, m2 = start, m3 = start;
			for (int j = 0; j < taps; ++j) {
				const std::uint8_t *p = taps_[size_t(j)] + x;
				m0 = extreme_v(m0, cv::vx_load(p));
				m1 = extreme_v(m1, cv::vx_load(p + lanes));
				m2 = extreme_v(m2, cv::vx_load(p + 2 * lanes));
				m3 = extreme_v(m3, cv::vx_load(p + 3 * lanes));
			}
			cv::v_store(out + x, m0);
			cv::v_store(out + x + lanes, m1);
			cv::v_store(out + x + 2 * lanes, m2);
			cv::v_store(out + x + 3 * lanes, m3);
		}
		if (inner_end - x > 0 && inner_end - inner_begin >= lanes) {
			for (;; x += lanes) {
				if (x > inner_end - lanes)
					x = inner_end - lanes;
				cv::v_uint8 m = start;
				for (int j = 0; j < taps; ++j)
					m = extreme_v(m, cv::vx_load(taps_[size_t(j)] + x));
				cv::v_store(out + x, m);
				if (x == inner_end - lanes) {
					x = inner_end;
					break;
				}
			}
		}
#endif
		for (; x < width; ++x)
			one(x);
	}
}

template <bool Max> void Morphology::apply_wide(const cv::Mat &src, cv::Mat &dst)
{
	const int width = src.cols;
	for (int y = 0; y < src.rows; ++y) {
		std::uint8_t *out = dst.ptr<std::uint8_t>(y);
		std::fill(out, out + width, neutral<Max>());
		for (const Run &run : runs_) {
			const int sy = y + run.dy;
			if (sy < 0 || sy >= src.rows)
				continue;
			row_extreme<Max>(src.ptr<std::uint8_t>(sy), width, run, out);
		}
	}
}

void Morphology::dilate(const cv::Mat &src, cv::Mat &dst)
{
	if (valid())
		apply<true>(src, dst);
}

void Morphology::erode(const cv::Mat &src, cv::Mat &dst)
{
	if (valid())
		apply<false>(src, dst);
}

void Morphology::open(const cv::Mat &src, cv::Mat &dst)
{
	if (!valid())
		return;
	apply<false>(src, between_);
	apply<true>(between_, dst);
}

void Morphology::close(const cv::Mat &src, cv::Mat &dst)
{
	if (!valid())
		return;
	apply<true>(src, between_);
	apply<false>(between_, dst);
}

} // namespace handtrack
