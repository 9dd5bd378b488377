#include "handtrack/face_detector.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace handtrack
{

FaceDetector::FaceDetector(const FaceConfig &config, bool search_around_face, RowPool *pool)
    : config_(config),
      search_around_face_(search_around_face &&
			  (config.search_margin_widths > 0 || config.local_size_ratio < 1.6 ||
			   config.local_face_px > 0 || config.local_interval > 1)),
      own_cascade_(search_around_face), pool_(pool)
{
	// Room for a few faces' rectangles, so that the output does not grow in steady state.
	faces_.reserve(16);
}

bool FaceDetector::load(std::string *error)
{
	// A cascade HaarCascade does not take (LBP, trees, tilted features) runs in OpenCV.
	if (own_cascade_ && !fast_cascade_.load(config_.cascade_path))
		own_cascade_ = false;
	if (!own_cascade_ && !cascade_.load(config_.cascade_path)) {
		if (error)
			*error = "cannot load face cascade '" + config_.cascade_path +
				 "' (Debian package opencv-data)";
		return false;
	}
	return true;
}

void FaceDetector::reset()
{
	last_.reset();
	frame_ = 0;
	since_seen_ = 0;
}

void FaceDetector::shrink(const cv::Mat &src, double k, AreaResize &resize, cv::Mat &dst)
{
	// The same pixels; cv::resize builds its tables on the heap on every call.
	if (own_cascade_ && resize.resize(src, cv::Size(), k, k, dst))
		return;
	cv::resize(src, dst, cv::Size(), k, k, cv::INTER_AREA);
}

std::optional<cv::Rect> FaceDetector::detect(const cv::Mat &grey)
{
	double scale = 1.0;
	const cv::Mat *img = &grey;
	if (config_.detect_width > 0 && grey.cols > config_.detect_width) {
		scale = double(config_.detect_width) / grey.cols;
		shrink(grey, scale, small_resize_, small_);
		img = &small_;
	}
	frame_height_ = grey.rows;
	cv::Rect roi(0, 0, img->cols, config_.top_half_only ? img->rows / 2 : img->rows);
	const int min_side = std::max(12, int(config_.min_size_fraction * img->rows));
	cv::Size min_size(min_side, min_side), max_size;
	const bool local = search_around_face_ && jump_rule_holds();
	if (local) {
		// plausible() would reject every face outside this square or of
		// another size, so the cascade need not look for them.
		const double w = last_->width * scale;
		const double cx = (last_->x + last_->width / 2.0) * scale;
		const double cy = (last_->y + last_->height / 2.0) * scale;
		// 0: the whole area, with the sizes below only.
		if (config_.search_margin_widths > 0) {
			const double r = config_.search_margin_widths * w;
			roi &= cv::Rect(cvFloor(cx - r), cvFloor(cy - r), cvCeil(2 * r),
					cvCeil(2 * r));
		}
		// The large windows around a face are the costly ones, so the sizes
		// are kept near the known face's while the cascade keeps finding it;
		// after a miss, every size the jump rule allows (with a pyramid step
		// of slack either way: a group of windows straddling a bound
		// averages to a size inside it).
		const bool narrow = since_seen_ == 0;
		const double ratio = narrow ? std::min(1.6, config_.local_size_ratio) : 1.6;
		const double slack = narrow ? 1.0 : config_.scale_factor;
		const int lo = std::max(min_side, int(std::floor(w / ratio / slack)));
		min_size = cv::Size(lo, lo);
		const int hi = int(std::ceil(ratio * w * slack));
		max_size = cv::Size(hi, hi);
		++local_searches_;
	} else {
		++full_searches_;
	}
	faces_.clear();
	// Around a known face the region may be shrunk so that the face spans
	// about local_face_px: the windows near a face go deep into the cascade,
	// so their number, not the region's area, is what the search costs.
	double k = 1.0;
	const cv::Mat *search = img;
	// A region cut by the frame's edge may be too small for the smallest face.
	const bool room = roi.width >= min_size.width && roi.height >= min_size.height;
	if (room && local && config_.local_face_px > 0 &&
	    last_->width * scale > config_.local_face_px) {
		k = config_.local_face_px / (last_->width * scale);
		shrink((*img)(roi), k, local_resize_, local_);
		search = &local_;
		const int lo = std::max(24, int(std::floor(min_size.width * k)));
		min_size = cv::Size(lo, lo);
		max_size = cv::Size(int(std::ceil(max_size.width * k)),
				    int(std::ceil(max_size.height * k)));
	}
	const cv::Mat view = !room ? cv::Mat() : search == img ? (*img)(roi) : local_;
	if (room && view.cols >= min_size.width && view.rows >= min_size.height) {
		if (own_cascade_)
			fast_cascade_.detect(view, faces_, config_.scale_factor,
					     config_.min_neighbors, min_size, max_size, pool_);
		else
			cascade_.detectMultiScale(view, faces_, config_.scale_factor,
						  config_.min_neighbors, 0, min_size, max_size);
	}
	if (k != 1.0)
		for (cv::Rect &f : faces_)
			f = cv::Rect(cvRound(f.x / k), cvRound(f.y / k), cvRound(f.width / k),
				     cvRound(f.height / k));
	const double inv = 1.0 / scale;
	std::optional<cv::Rect> best;
	for (const cv::Rect &found : faces_) {
		const cv::Rect f = found + roi.tl();
		const cv::Rect full(cvRound(f.x * inv), cvRound(f.y * inv), cvRound(f.width * inv),
				    cvRound(f.height * inv));
		if (!plausible(full))
			continue;
		// The signer is the largest plausible face in view.
		if (!best || full.area() > best->area())
			best = full;
	}
	return best;
}

bool FaceDetector::jump_rule_holds() const
{
	return config_.max_jump_widths > 0.0 && last_ &&
	       since_seen_ <= config_.relocate_after_frames;
}

bool FaceDetector::plausible(const cv::Rect &f) const
{
	if (f.y + f.height / 2.0 > config_.max_centre_height * frame_height_)
		return false;
	if (!jump_rule_holds())
		return true;
	const double jump = std::hypot(f.x + f.width / 2.0 - (last_->x + last_->width / 2.0),
				       f.y + f.height / 2.0 - (last_->y + last_->height / 2.0));
	const double size = double(f.width) / last_->width;
	return jump <= config_.max_jump_widths * last_->width && size > 0.6 && size < 1.6;
}

FaceDetector::Result FaceDetector::process(const cv::Mat &, const cv::Mat &grey)
{
	Result r;
	// Around a known face, the cascade may run less often (local_interval).
	const long interval = search_around_face_ && jump_rule_holds()
				      ? std::max(config_.detect_interval, config_.local_interval)
				      : config_.detect_interval;
	const bool run = interval <= 1 || frame_ % interval == 0 || !last_;
	++frame_;
	if (run) {
		if (auto f = detect(grey)) {
			last_ = f;
			since_seen_ = 0;
			r.face = f;
			r.detected = true;
			return r;
		}
		++since_seen_;
	} else {
		++since_seen_;
	}
	if (last_ && since_seen_ <= config_.hold_frames)
		r.face = last_;
	else if (since_seen_ > config_.hold_frames)
		last_.reset();
	return r;
}

} // namespace handtrack
