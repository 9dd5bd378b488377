#include "handtrack/downscale.hpp"

#include <cstdint>

namespace handtrack
{

namespace
{

// Factor 0: the factor comes at run time; otherwise the compiler unrolls the block.
template <int Channels, int Factor>
void downscale(const cv::Mat &src, int factor, cv::Mat &dst, int begin, int end)
{
	const int f = Factor ? Factor : factor, area = f * f;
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
				// INTER_AREA's own rounding: halves up at factor 2 (its vector
				// path), otherwise the float mean rounded half to even.
				out[x * Channels + c] =
					f == 2 ? uchar((sum + 2) >> 2)
					       : cv::saturate_cast<uchar>(float(sum) *
									  (1.f / float(area)));
			}
	}
}

} // namespace

bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst, RowPool *pool)
{
	if ((src.type() != CV_8UC1 && src.type() != CV_8UC3) || factor < 1 || factor > 64 ||
	    src.cols < factor || src.rows < factor || src.cols % factor || src.rows % factor)
		return false;
	dst.create(src.rows / factor, src.cols / factor, src.type());
	const bool colour = src.channels() == 3;
	auto body = [&](int, int begin, int end) {
		if (factor == 2)
			colour ? downscale<3, 2>(src, factor, dst, begin, end)
			       : downscale<1, 2>(src, factor, dst, begin, end);
		else
			colour ? downscale<3, 0>(src, factor, dst, begin, end)
			       : downscale<1, 0>(src, factor, dst, begin, end);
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

} // namespace handtrack
