#include "handtrack/downscale.hpp"

#include <cstdint>

namespace handtrack
{

namespace
{

// Factor 0: the factor comes at run time; otherwise the compiler unrolls the block.
template <int Channels, int Factor> void downscale(const cv::Mat &src, int factor, cv::Mat &dst)
{
	const int f = Factor ? Factor : factor, area = f * f;
	for (int y = 0; y < dst.rows; ++y) {
		uchar *out = dst.ptr<uchar>(y);
		for (int x = 0; x < dst.cols; ++x)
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

bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst)
{
	if ((src.type() != CV_8UC1 && src.type() != CV_8UC3) || factor < 1 || factor > 64 ||
	    src.cols < factor || src.rows < factor || src.cols % factor || src.rows % factor)
		return false;
	dst.create(src.rows / factor, src.cols / factor, src.type());
	const bool colour = src.channels() == 3;
	if (factor == 2)
		colour ? downscale<3, 2>(src, factor, dst) : downscale<1, 2>(src, factor, dst);
	else
		colour ? downscale<3, 0>(src, factor, dst) : downscale<1, 0>(src, factor, dst);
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
