#include "image_encoder.hpp"

#include <png.h>
#include <turbojpeg.h>

#include <csetjmp>

namespace handtrack
{

namespace
{

void append_bytes(png_structp png, png_bytep data, png_size_t length)
{
	auto *out = static_cast<std::vector<unsigned char> *>(png_get_io_ptr(png));
	out->insert(out->end(), data, data + length);
}

void flush_nothing(png_structp) {}

void ignore_warning(png_structp, png_const_charp) {}

// libpng reports errors by longjmp to the setjmp here: nothing with a destructor lives in this
// frame, so none is skipped.
const char *write_png(png_structp png, png_infop info, const cv::Mat &bgr, int level,
		      std::vector<unsigned char> *out)
{
	if (setjmp(png_jmpbuf(png)))
		return "libpng failed to encode the image";
	png_set_write_fn(png, out, append_bytes, flush_nothing);
	png_set_IHDR(png, info, png_uint_32(bgr.cols), png_uint_32(bgr.rows), 8, PNG_COLOR_TYPE_RGB,
		     PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
	png_set_compression_level(png, level);
	png_write_info(png, info);
	png_set_bgr(png); // the rows are BGR in memory, RGB in the file
	for (int y = 0; y < bgr.rows; ++y)
		png_write_row(png, bgr.ptr<png_byte>(y));
	png_write_end(png, info);
	return nullptr;
}

} // namespace

bool encode_png(const cv::Mat &bgr, int level, std::vector<unsigned char> &out, std::string *error)
{
	out.clear();
	if (bgr.type() != CV_8UC3 || bgr.empty()) {
		if (error)
			*error = "PNG: the image must be a non-empty CV_8UC3";
		return false;
	}
	png_structp png =
		png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, ignore_warning);
	png_infop info = png ? png_create_info_struct(png) : nullptr;
	const char *failure = png && info ? write_png(png, info, bgr, level, &out)
					  : "libpng cannot start an encoder";
	png_destroy_write_struct(png ? &png : nullptr, info ? &info : nullptr);
	if (failure) {
		out.clear();
		if (error)
			*error = std::string("PNG: ") + failure;
		return false;
	}
	return true;
}

JpegEncoder::JpegEncoder() : handle_(tjInitCompress()) {}

JpegEncoder::~JpegEncoder()
{
	if (handle_)
		tjDestroy(static_cast<tjhandle>(handle_));
}

bool JpegEncoder::encode(const cv::Mat &bgr, int quality, std::vector<unsigned char> &out,
			 std::string *error)
{
	const auto fail = [&](const std::string &why) {
		out.clear();
		if (error)
			*error = "JPEG: " + why;
		return false;
	};
	if (!handle_)
		return fail(tjGetErrorStr());
	if (bgr.type() != CV_8UC3 || bgr.empty())
		return fail("the image must be a non-empty CV_8UC3");
	out.resize(tjBufSize(bgr.cols, bgr.rows, TJSAMP_420));
	unsigned char *dst = out.data();
	unsigned long size = out.size();
	// TJFLAG_NOREALLOC: into out's own buffer, which tjBufSize made large enough for any image.
	if (tjCompress2(static_cast<tjhandle>(handle_), bgr.ptr(), bgr.cols, int(bgr.step[0]),
			bgr.rows, TJPF_BGR, &dst, &size, TJSAMP_420, quality,
			TJFLAG_NOREALLOC) != 0)
		return fail(tjGetErrorStr2(static_cast<tjhandle>(handle_)));
	out.resize(size);
	return true;
}

} // namespace handtrack
