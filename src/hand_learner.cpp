#include "handtrack/hand_learner.hpp"

#include "handtrack/colour_bins.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace handtrack
{

HandLearner::HandLearner(const LearningConfig &config, Kernels kernels, RowPool *pool)
    : config_(config), kernels_(kernels),
      databases_{FeatureDatabase(config.capacity, config.flann_trees, config.flann_checks,
				 config.rebuild_fraction, kernels),
		 FeatureDatabase(config.capacity, config.flann_trees, config.flann_checks,
				 config.rebuild_fraction, kernels)},
      sift_(cv::SIFT::create(config.sift_features, 3, config.sift_contrast)), pool_(pool)
{
	own_sift_ = kernels == Kernels::Fast && config.max_region > 0;
	extractors_.resize(own_sift_ && pool ? size_t(pool->threads()) : 1);
	if (!own_sift_)
		return;
	SiftParams p;
	p.max_features = config.sift_features;
	p.contrast_threshold = config.sift_contrast;
	for (Extractor &e : extractors_) {
		e.sift = std::make_unique<Sift>(p, cv::Size(config.max_region, config.max_region));
		// Regions of a 320x240 frame shrunk to max_region; a larger one grows the buffers
		// once.
		e.area_resize.reserve(cv::Size(320, 240),
				      cv::Size(config.max_region, config.max_region));
		e.keypoints.reserve(size_t(e.sift->capacity()));
	}
	// Everything a frame fills, at its largest: the regions a frame can ask about (each
	// hand's own and its candidates'), their keypoints, the lookups' answers.
	const size_t cap = size_t(extractors_[0].sift->capacity());
	regions_.resize(size_t(2 * config.max_candidates + 2));
	for (Features &f : regions_) {
		f.at.reserve(cap);
		f.storage.create(int(cap), FeatureDatabase::kDescriptorSize, CV_32F);
	}
	pending_.reserve(regions_.size());
	matches_.reserve(cap);
	keep_.reserve(cap);
	drop_.reserve(cap);
	candidate_matches_.resize(size_t(config.max_candidates));
	for (std::vector<FeatureMatch> &m : candidate_matches_)
		m.reserve(cap);
}

void HandLearner::reset()
{
	for (FeatureDatabase &db : databases_)
		db.clear();
	regions_used_ = 0;
}

void HandLearner::set_frame(const cv::Mat &grey, const cv::Mat *source, double source_scale,
			    std::int64_t frame)
{
	grey_ = grey;
	source_ = source;
	source_scale_ = source_scale;
	frame_ = frame;
	regions_used_ = 0;
	// Every extractor's crop buffers for a region as large as the frames it reads, with the
	// first frame of a size: extract()'s bands must not grow them (nor allocate) later.
	if (!own_sift_)
		return;
	cv::Size most = grey.size();
	if (source)
		most = cv::Size(std::max(most.width, source->cols),
				std::max(most.height, source->rows));
	if (most.width <= reserved_.width && most.height <= reserved_.height)
		return;
	reserved_ = cv::Size(std::max(most.width, reserved_.width),
			     std::max(most.height, reserved_.height));
	for (Extractor &e : extractors_) {
		e.crop_buffer.create(reserved_, CV_8UC1);
		e.area_resize.reserve(reserved_, cv::Size(config_.max_region, config_.max_region));
	}
}

cv::Rect HandLearner::region(const cv::Rect &box, double enlarge, const cv::Size &frame)
{
	const double w = box.width * (1.0 + enlarge), h = box.height * (1.0 + enlarge);
	const double cx = box.x + box.width / 2.0, cy = box.y + box.height / 2.0;
	const cv::Rect grown(cvFloor(cx - w / 2.0), cvFloor(cy - h / 2.0), cvCeil(w), cvCeil(h));
	return grown & cv::Rect(cv::Point(), frame);
}

void HandLearner::grey_crop(const cv::Mat &bgr, Extractor &e) const
{
	if (kernels_ != Kernels::Fast) {
		cv::cvtColor(bgr, e.crop_grey, cv::COLOR_BGR2GRAY);
		return;
	}
	// A view of a buffer that only grows, so a region no larger than any before allocates
	// nothing.
	if (e.crop_buffer.cols < bgr.cols || e.crop_buffer.rows < bgr.rows)
		e.crop_buffer.create(std::max(e.crop_buffer.rows, bgr.rows),
				     std::max(e.crop_buffer.cols, bgr.cols), CV_8UC1);
	e.crop_grey = e.crop_buffer(cv::Rect(0, 0, bgr.cols, bgr.rows));
	grey_of_bgr(bgr, e.crop_grey);
}

long HandLearner::cached(const Cluster &c) const
{
	for (size_t i = 0; i < regions_used_; ++i)
		if (regions_[i].label == c.label && regions_[i].box == c.box)
			return long(i);
	return -1;
}

size_t HandLearner::claim(const Cluster &c)
{
	if (regions_used_ == regions_.size())
		regions_.emplace_back();
	Features &f = regions_[regions_used_];
	f.label = c.label;
	f.box = c.box;
	f.at.clear();
	return regions_used_++;
}

const HandLearner::Features &HandLearner::features(const cv::Mat &labels, const Cluster &c)
{
	const long i = cached(c);
	if (i >= 0)
		return regions_[size_t(i)];
	Features &f = regions_[claim(c)];
	fill(f, labels, extractors_[0]);
	return f;
}

void HandLearner::extract(const cv::Mat &labels, const std::vector<Cluster> &clusters,
			  const std::vector<int> &which)
{
	pending_.clear();
	for (int ci : which) {
		const Cluster &c = clusters[size_t(ci)];
		if (cached(c) < 0)
			pending_.push_back(claim(c));
	}
	if (pending_.empty())
		return;
	// Each band takes the next region not yet taken; a region's features do not depend
	// on which band's Sift extracts them.
	std::atomic<size_t> next{0};
	auto body = [&](int band, int, int) {
		for (size_t k; (k = next.fetch_add(1)) < pending_.size();)
			fill(regions_[pending_[k]], labels, extractors_[size_t(band)]);
	};
	if (pool_ && extractors_.size() > 1 && pending_.size() > 1)
		pool_->run(pool_->threads(), body);
	else
		body(0, 0, 0);
}

void HandLearner::fill(Features &f, const cv::Mat &labels, Extractor &e)
{
	const cv::Rect r = region(f.box, config_.box_enlarge, grey_.size());
	// Where the region is read: the processing frame, or the captured one.
	cv::Rect src = r;
	double to_processing = 1.0; // processing pixels per pixel of the read region
	const bool from_source = config_.source_resolution && source_ && source_scale_ != 1.0;
	if (from_source) {
		const double k = 1.0 / source_scale_;
		src = cv::Rect(int(r.x * k), int(r.y * k), int(std::ceil(r.width * k)),
			       int(std::ceil(r.height * k))) &
		      cv::Rect(cv::Point(), source_->size());
		if (src.empty())
			e.crop_grey.release();
		else
			grey_crop((*source_)(src), e);
		to_processing = source_scale_;
	} else if (kernels_ == Kernels::Fast) {
		e.crop_grey = grey_(r); // SIFT reads a view as well as a copy
	} else {
		grey_(r).copyTo(e.crop_grey);
	}
	const cv::Mat *image = &e.crop_grey;
	double shrink = 1.0; // read-region pixels per SIFT pixel
	const int longer = std::max(src.width, src.height);
	if (config_.max_region > 0 && longer > config_.max_region) {
		shrink = double(longer) / config_.max_region;
		const cv::Size size(std::max(1, cvRound(src.width / shrink)),
				    std::max(1, cvRound(src.height / shrink)));
		// The same pixels; cv::resize builds its tables on the heap on every call.
		if (kernels_ != Kernels::Fast ||
		    !e.area_resize.resize(e.crop_grey, size, 0, 0, e.crop_scaled))
			cv::resize(e.crop_grey, e.crop_scaled, size, 0, 0, cv::INTER_AREA);
		image = &e.crop_scaled;
	}
	std::vector<cv::KeyPoint> &keypoints = e.keypoints;
	keypoints.clear();
	if (image->cols < 8 || image->rows < 8) {
		f.descriptors.release();
	} else if (e.sift) {
		cv::Mat found;
		const int n = e.sift->detect_and_compute(*image, keypoints, found);
		// The next call overwrites Sift's rows: this region's are kept with it.
		if (f.storage.empty())
			f.storage.create(e.sift->capacity(), FeatureDatabase::kDescriptorSize,
					 CV_32F);
		if (n > 0) {
			f.descriptors = f.storage.rowRange(0, n);
			found.copyTo(f.descriptors);
		} else {
			f.descriptors.release();
		}
		++sift_runs_;
	} else {
		sift_->detectAndCompute(*image, cv::noArray(), keypoints, f.descriptors);
		++sift_runs_;
	}
	for (const cv::KeyPoint &k : keypoints) {
		const double x = (src.x + k.pt.x * shrink) * to_processing;
		const double y = (src.y + k.pt.y * shrink) * to_processing;
		f.at.emplace_back(std::clamp(cvFloor(x), 0, labels.cols - 1),
				  std::clamp(cvFloor(y), 0, labels.rows - 1));
	}
	if (f.descriptors.rows != int(f.at.size()))
		f.descriptors.release(), f.at.clear();
}

int HandLearner::learn(Side s, const cv::Mat &labels, const Cluster &c)
{
	const Features &f = features(labels, c);
	if (f.descriptors.empty())
		return 0;
	FeatureDatabase &mine = databases_[size_t(index(s))];
	FeatureDatabase &theirs = databases_[size_t(index(other(s)))];
	// A keypoint on another cluster's pixels belongs to that cluster (the
	// other hand, a skin-coloured object beside this one), not to this hand.
	keep_.resize(size_t(f.descriptors.rows));
	for (size_t i = 0; i < f.at.size(); ++i) {
		const int l = labels.at<int>(f.at[i]);
		keep_[i] = l == 0 || l == c.label;
	}
	if (config_.overlap_distance > 0 && !theirs.empty()) {
		theirs.nearest(f.descriptors, matches_);
		drop_.clear();
		for (const FeatureMatch &m : matches_)
			if (m.entry >= 0 && m.distance < config_.overlap_distance) {
				keep_[size_t(m.query)] = 0;
				drop_.push_back(m.entry);
			}
		for (int e : drop_)
			theirs.remove(e);
	}
	mine.add(f.descriptors, &keep_, frame_);
	return int(std::count(keep_.begin(), keep_.end(), 1));
}

void HandLearner::vote(Side s, const cv::Mat &labels, const std::vector<Cluster> &clusters,
		       const std::vector<int> &candidates, std::vector<int> &votes)
{
	votes.assign(candidates.size(), 0);
	FeatureDatabase &db = databases_[size_t(index(s))];
	if (db.empty())
		return;
	if (candidate_matches_.size() < candidates.size())
		candidate_matches_.resize(candidates.size());
	float smallest = std::numeric_limits<float>::infinity();
	for (size_t i = 0; i < candidates.size(); ++i) {
		const Features &f = features(labels, clusters[size_t(candidates[i])]);
		db.nearest(f.descriptors, candidate_matches_[i]);
		for (const FeatureMatch &m : candidate_matches_[i])
			if (m.entry >= 0)
				smallest = std::min(smallest, m.distance);
	}
	const double limit = config_.max_match_distance;
	for (size_t i = 0; i < candidates.size(); ++i) {
		const Cluster &c = clusters[size_t(candidates[i])];
		const Features &f = features(labels, c);
		for (const FeatureMatch &m : candidate_matches_[i]) {
			// Below twice the smallest; the smallest itself always counts
			// (a distance of 0 would otherwise keep nothing).
			const bool near = m.distance < 2.0f * smallest || m.distance == smallest;
			if (m.entry < 0 || !near || (limit > 0 && m.distance > limit))
				continue;
			const cv::Point p = f.at[size_t(m.query)];
			votes[i] += labels.at<int>(p) == c.label ? 2 : 1;
			db.touch(m.entry, frame_);
		}
	}
}

} // namespace handtrack
