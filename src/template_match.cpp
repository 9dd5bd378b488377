#include "handtrack/template_match.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack
{

namespace simd
{
// src/simd/correlation_kernel.hpp's cross_row, built per ISA.
#if defined(HANDTRACK_CORRELATION_SSE2)
void cross_row_sse2(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out);
#endif
#if defined(HANDTRACK_CORRELATION_AVX2)
void cross_row_avx2(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out);
#endif
#if defined(HANDTRACK_CORRELATION_NEON)
void cross_row_neon(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out);
#endif
} // namespace simd

namespace
{

using CrossRow = void (*)(const std::uint32_t *, std::size_t, const std::uint32_t *, int, int, int,
			  std::uint32_t *);

CrossRow kernel_for(Isa isa)
{
	switch (isa) {
#if defined(HANDTRACK_CORRELATION_SSE2)
	case Isa::Sse2:
		return simd::cross_row_sse2;
#endif
#if defined(HANDTRACK_CORRELATION_AVX2)
	case Isa::Avx2:
		return simd::cross_row_avx2;
#endif
#if defined(HANDTRACK_CORRELATION_NEON)
	case Isa::Neon:
		return simd::cross_row_neon;
#endif
	default:
		return nullptr;
	}
}

// Words past a pair row's last pixel: a kernel's last vector of placements reads up to one
// vector (8 words on AVX2) past the last placement, which is tw - 1 words before the row's end.
constexpr int kPairPad = 16;
// The most template pixels a kernel's 32-bit lanes sum exactly: 66,051 x 255^2 < 2^32.
constexpr int kBandPixels = 66051;

} // namespace

void TemplateMatcher::reserve(cv::Size max_image)
{
	const size_t w = size_t(std::max(max_image.width, 0)),
		     h = size_t(std::max(max_image.height, 0));
	if (column_sum_.size() < w) {
		column_sum_.assign(w, 0);
		column_sq_.assign(w, 0);
		cross_.assign(w, 0);
		band_ = std::make_unique_for_overwrite<std::uint32_t[]>(w + kPairPad);
	}
	const size_t image_words = (w + kPairPad) * h, templ_words = (w + 1) / 2 * h;
	if (image_pairs_size_ < image_words) {
		image_pairs_ = std::make_unique_for_overwrite<std::uint32_t[]>(image_words);
		image_pairs_size_ = image_words;
	}
	if (templ_pairs_size_ < templ_words) {
		templ_pairs_ = std::make_unique_for_overwrite<std::uint32_t[]>(templ_words);
		templ_pairs_size_ = templ_words;
	}
}

bool TemplateMatcher::fits(const cv::Mat &image, const cv::Mat &templ, Isa isa) const
{
	return image.type() == CV_8UC1 && templ.type() == CV_8UC1 && !templ.empty() &&
	       templ.cols <= image.cols && templ.rows <= image.rows && templ.cols <= 33000 &&
	       isa_available(isa) && (isa == Isa::Scalar || kernel_for(isa));
}

void TemplateMatcher::prepare(const cv::Mat &image, const cv::Mat &templ, Isa isa)
{
	if (isa == Isa::Scalar)
		return;
	const int w = image.cols, tw = templ.cols;
	stride_ = size_t(w) + kPairPad;
	pairs_ = (tw + 1) / 2;
	for (int y = 0; y < image.rows; ++y) {
		const uchar *in = image.ptr<uchar>(y);
		std::uint32_t *p = image_pairs_.get() + size_t(y) * stride_;
		for (int x = 0; x + 1 < w; ++x)
			p[x] = std::uint32_t(in[x]) | std::uint32_t(in[x + 1]) << 16;
		// The pixel past the row pairs with an odd template's zero.
		p[w - 1] = in[w - 1];
		std::fill_n(p + w, kPairPad, 0u);
	}
	for (int y = 0; y < templ.rows; ++y) {
		const uchar *t = templ.ptr<uchar>(y);
		std::uint32_t *p = templ_pairs_.get() + size_t(y) * size_t(pairs_);
		for (int j = 0; j < pairs_; ++j)
			p[j] = std::uint32_t(t[2 * j]) |
			       (2 * j + 1 < tw ? std::uint32_t(t[2 * j + 1]) << 16 : 0u);
	}
}

void TemplateMatcher::cross_row(const cv::Mat &image, const cv::Mat &templ, int oy, Isa isa)
{
	const int tw = templ.cols, th = templ.rows, nx = image.cols - tw + 1;
	std::int64_t *cross = cross_.data();
	if (isa == Isa::Scalar) {
		for (int ox = 0; ox < nx; ++ox) {
			std::int64_t c = 0;
			for (int y = 0; y < th; ++y) {
				const uchar *in = image.ptr<uchar>(oy + y) + ox,
					    *t = templ.ptr<uchar>(y);
				std::int32_t r = 0;
				for (int x = 0; x < tw; ++x)
					r += std::int32_t(in[x]) * std::int32_t(t[x]);
				c += r;
			}
			cross[ox] = c;
		}
		return;
	}
	const CrossRow kernel = kernel_for(isa);
	// Bands of template rows small enough for the kernel's 32-bit sums.
	const int band_rows = std::max(1, kBandPixels / (2 * pairs_));
	std::uint32_t *band = band_.get();
	for (int y0 = 0; y0 < th; y0 += band_rows) {
		const int rows = std::min(band_rows, th - y0);
		kernel(image_pairs_.get() + size_t(oy + y0) * stride_, stride_,
		       templ_pairs_.get() + size_t(y0) * size_t(pairs_), pairs_, rows, nx, band);
		if (y0 == 0)
			for (int ox = 0; ox < nx; ++ox)
				cross[ox] = band[ox];
		else
			for (int ox = 0; ox < nx; ++ox)
				cross[ox] += band[ox];
	}
}

bool TemplateMatcher::cross_terms(const cv::Mat &image, const cv::Mat &templ, cv::Mat &out, Isa isa)
{
	if (!fits(image, templ, isa))
		return false;
	reserve(image.size());
	const int nx = image.cols - templ.cols + 1, ny = image.rows - templ.rows + 1;
	out.create(ny, nx, CV_64F);
	prepare(image, templ, isa);
	for (int oy = 0; oy < ny; ++oy) {
		cross_row(image, templ, oy, isa);
		double *o = out.ptr<double>(oy);
		for (int ox = 0; ox < nx; ++ox)
			o[ox] = double(cross_[size_t(ox)]);
	}
	return true;
}

bool TemplateMatcher::best(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &out, Isa isa)
{
	if (!fits(image, templ, isa))
		return false;
	reserve(image.size());
	const int tw = templ.cols, th = templ.rows;
	const int nx = image.cols - tw + 1, ny = image.rows - th + 1;
	const double n = double(tw) * th;
	std::int64_t t_sum = 0, t_sum2 = 0;
	for (int y = 0; y < th; ++y) {
		const uchar *t = templ.ptr<uchar>(y);
		for (int x = 0; x < tw; ++x) {
			t_sum += t[x];
			t_sum2 += t[x] * t[x];
		}
	}
	// sum (T - mean T)^2 = sum T^2 - (sum T)^2 / n, and likewise for the window.
	const double t_var = double(t_sum2) - double(t_sum) * double(t_sum) / n;
	// A flat template matches everywhere alike: 1 at the first placement, as OpenCV has it.
	if (!(t_var > 0.0)) {
		out = {1.0, {0, 0}};
		return true;
	}
	prepare(image, templ, isa);
	out = {-2.0, {0, 0}};
	std::int32_t *col = column_sum_.data(), *col2 = column_sq_.data();
	const std::int64_t *cross = cross_.data();
	// Column sums of the rows under the first placement row; then they slide down.
	std::fill_n(col, image.cols, 0);
	std::fill_n(col2, image.cols, 0);
	for (int y = 0; y < th; ++y) {
		const uchar *in = image.ptr<uchar>(y);
		for (int x = 0; x < image.cols; ++x) {
			col[x] += in[x];
			col2[x] += in[x] * in[x];
		}
	}
	for (int oy = 0; oy < ny; ++oy) {
		if (oy > 0) {
			const uchar *gone = image.ptr<uchar>(oy - 1),
				    *come = image.ptr<uchar>(oy + th - 1);
			for (int x = 0; x < image.cols; ++x) {
				col[x] += come[x] - gone[x];
				col2[x] += come[x] * come[x] - gone[x] * gone[x];
			}
		}
		cross_row(image, templ, oy, isa);
		std::int64_t w_sum = 0, w_sum2 = 0;
		for (int x = 0; x < tw; ++x) {
			w_sum += col[x];
			w_sum2 += col2[x];
		}
		for (int ox = 0; ox < nx; ++ox) {
			if (ox > 0) {
				w_sum += col[ox + tw - 1] - col[ox - 1];
				w_sum2 += col2[ox + tw - 1] - col2[ox - 1];
			}
			const double w_var = double(w_sum2) - double(w_sum) * double(w_sum) / n;
			const double num = double(cross[ox]) - double(w_sum) * double(t_sum) / n;
			const double den = std::sqrt(std::max(w_var, 0.0) * t_var);
			// Rounding can carry a perfect match a hair past 1.
			const double score = den > 0.0 ? std::clamp(num / den, -1.0, 1.0) : 0.0;
			if (score > out.score)
				out = {score, {ox, oy}};
		}
	}
	return true;
}

} // namespace handtrack
