#include "handtrack/template_match.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack
{

void TemplateMatcher::reserve(int max_width)
{
	const size_t n = size_t(std::max(max_width, 0));
	if (column_sum_.size() >= n)
		return;
	column_sum_.assign(n, 0);
	column_sq_.assign(n, 0);
	cross_.assign(n, 0);
}

bool TemplateMatcher::best(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &out)
{
	if (image.type() != CV_8UC1 || templ.type() != CV_8UC1 || templ.empty() ||
	    templ.cols > image.cols || templ.rows > image.rows || templ.cols > 33000)
		return false;
	reserve(image.cols);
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
	out = {-2.0, {0, 0}};
	std::int32_t *col = column_sum_.data(), *col2 = column_sq_.data();
	std::int64_t *cross = cross_.data();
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
		// The cross term of every placement in this row, a row of the template against
		// a row of the image at a time: a dot product of bytes the compiler vectorises.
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
