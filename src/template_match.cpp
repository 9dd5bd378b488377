#include "handtrack/template_match.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace handtrack
{

bool best_template_match(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &best)
{
	if (image.type() != CV_8UC1 || templ.type() != CV_8UC1 || templ.empty() ||
	    templ.cols > image.cols || templ.rows > image.rows)
		return false;
	const int tw = templ.cols, th = templ.rows;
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
		best = {1.0, {0, 0}};
		return true;
	}
	best = {-2.0, {0, 0}};
	for (int oy = 0; oy + th <= image.rows; ++oy)
		for (int ox = 0; ox + tw <= image.cols; ++ox) {
			// Per row in 32 bits (a row of 255 x 255 products fits below 2^31
			// for templates up to 33,000 pixels wide), summed in 64.
			std::int64_t w_sum = 0, w_sum2 = 0, cross = 0;
			for (int y = 0; y < th; ++y) {
				const uchar *w = image.ptr<uchar>(oy + y) + ox;
				const uchar *t = templ.ptr<uchar>(y);
				std::int32_t s = 0, s2 = 0, c = 0;
				for (int x = 0; x < tw; ++x) {
					s += w[x];
					s2 += w[x] * w[x];
					c += w[x] * t[x];
				}
				w_sum += s;
				w_sum2 += s2;
				cross += c;
			}
			const double w_var = double(w_sum2) - double(w_sum) * double(w_sum) / n;
			const double num = double(cross) - double(w_sum) * double(t_sum) / n;
			const double den = std::sqrt(std::max(w_var, 0.0) * std::max(t_var, 0.0));
			// Rounding can carry a perfect match a hair past 1.
			const double score = den > 0.0 ? std::clamp(num / den, -1.0, 1.0) : 0.0;
			if (score > best.score)
				best = {score, {ox, oy}};
		}
	return true;
}

} // namespace handtrack
