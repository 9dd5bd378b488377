// Camera pixel formats into the tracker's BGR: YUYV, NV12, MJPEG (libjpeg-turbo), GREY, BGR3 and
// RGB3, written straight into a preallocated frame (the ring's slot).
//
// Inputs: one buffer as the driver filled it (bytes used, bytes per line). Outputs: a CV_8UC3
// frame of the configured size. State: the format, and a JPEG decoder made once. Cost: one pass
// over the frame; allocates only when the output frame has another size (never in the ring).
// Data too short for the format, or a JPEG that does not decode to the size, is refused with a
// reason and the output left as it was, so a corrupt frame can be counted and skipped.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>

namespace handtrack
{

class PixelConverter
{
public:
	PixelConverter();
	~PixelConverter();
	PixelConverter(const PixelConverter &) = delete;
	PixelConverter &operator=(const PixelConverter &) = delete;

	// bytes_per_line 0 means tightly packed. False with *error for a format handtrack does
	// not convert or a line shorter than the width needs.
	bool configure(std::uint32_t fourcc, cv::Size size, std::uint32_t bytes_per_line,
		       std::string *error);
	bool convert(const std::uint8_t *data, std::size_t bytes, cv::Mat &bgr, std::string *why);

	std::uint32_t fourcc() const { return fourcc_; }
	cv::Size size() const { return size_; }

private:
	bool decode_jpeg(const std::uint8_t *data, std::size_t bytes, cv::Mat &bgr,
			 std::string *why);

	std::uint32_t fourcc_ = 0;
	cv::Size size_;
	std::size_t stride_ = 0;
	void *jpeg_ = nullptr; // tjhandle, made on the first MJPEG configure
};

} // namespace handtrack
