// PNG and JPEG encoders for the overlay's images (platform/overlay_sink.cpp), on libpng and
// libjpeg-turbo directly: OpenCV's imgcodecs would map GDAL, GDCM and the rest of its codec
// libraries (tens of MB resident) into the daemon for two formats it needs.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace handtrack
{

// bgr (CV_8UC3) as a PNG file's bytes, 8 bits per channel, RGB, zlib level 0..9, into out
// (replaced; its capacity is kept). False with *error set when libpng fails.
bool encode_png(const cv::Mat &bgr, int level, std::vector<unsigned char> &out, std::string *error);

// Baseline JPEG of CV_8UC3 BGR images, 4:2:0, at a quality of 1..100; one per thread.
class JpegEncoder
{
public:
	JpegEncoder();
	~JpegEncoder();
	JpegEncoder(const JpegEncoder &) = delete;
	JpegEncoder &operator=(const JpegEncoder &) = delete;

	// out is replaced by the file's bytes. False with *error set on failure.
	bool encode(const cv::Mat &bgr, int quality, std::vector<unsigned char> &out,
		    std::string *error);

private:
	void *handle_; // tjhandle
};

} // namespace handtrack
