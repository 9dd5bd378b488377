#include "handtrack/detector_training.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <random>

namespace handtrack
{

namespace
{

// The degraded copy of a crop: shrunk, blurred, sometimes mirrored. The draws
// come from the engine's raw output (the standard distributions differ between
// standard libraries) seeded by the sample and copy, so every run is the same.
void degrade(const cv::Mat &crop, std::uint32_t seed, int copy, cv::Mat &small, cv::Mat &out)
{
	std::mt19937 rng(seed ^ (0x9e3779b9u * std::uint32_t(copy + 1)));
	const double unit1 = double(rng()) / 4294967296.0, unit2 = double(rng()) / 4294967296.0;
	const int shorter = std::max(1, std::min(crop.cols, crop.rows));
	const double side = 12.0 + 24.0 * unit1;
	const double k = std::min(1.0, side / shorter);
	cv::resize(crop, small,
		   cv::Size(std::max(1, int(std::lround(crop.cols * k))),
			    std::max(1, int(std::lround(crop.rows * k)))),
		   0, 0, cv::INTER_AREA);
	const double sigma = 1.5 * unit2;
	if (sigma > 0.3)
		cv::GaussianBlur(small, small, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
	if (copy % 2 == 1)
		cv::flip(small, out, 1);
	else
		small.copyTo(out);
}

std::uint32_t sample_seed(const PatchSample &s)
{
	return source_hash(s.image.string() + "#" + std::to_string(s.frame) + "#" +
			   std::to_string(s.box.x) + "," + std::to_string(s.box.y) + "," +
			   std::to_string(s.box.width) + "," + std::to_string(s.box.height));
}

} // namespace

bool extract_rows(const PatchSet &set, bool test, const FeatureSpec &spec,
		  const Augmentation &augment, FeatureRows &out, std::string *error,
		  const std::function<void(double)> &progress)
{
	std::vector<const PatchSample *> chosen;
	for (const PatchSample &s : set.samples)
		if (s.test == test)
			chosen.push_back(&s);
	const int copies = augment.copies();
	const int length = feature_length(spec);
	out.rows.create(int(chosen.size()) * copies, length, CV_32F);
	out.labels.assign(chosen.size() * size_t(copies), 0);

	// Samples are sorted by image: each image is read once. Images are split
	// into ranges, one per thread.
	std::vector<size_t> starts; // index of each image's first sample
	for (size_t i = 0; i < chosen.size(); ++i)
		if (i == 0 || chosen[i]->image != chosen[i - 1]->image ||
		    chosen[i]->frame != chosen[i - 1]->frame)
			starts.push_back(i);
	starts.push_back(chosen.size());
	const int images = int(starts.size()) - 1;
	std::vector<std::string> failures(size_t(std::max(images, 0)));
	std::atomic<int> done{0};
	std::mutex progress_mutex;
	cv::parallel_for_(cv::Range(0, images), [&](const cv::Range &range) {
		FeatureExtractor features(spec);
		VideoFrames videos; // a range's frames of one video come in increasing order
		cv::Mat image, flipped, small, degraded;
		for (int k = range.start; k < range.end; ++k) {
			const PatchSample &first = *chosen[starts[size_t(k)]];
			if (!read_sample_image(first, videos, image, &failures[size_t(k)]))
				continue;
			if (augment.mirror)
				cv::flip(image, flipped, 1);
			for (size_t i = starts[size_t(k)]; i < starts[size_t(k) + 1]; ++i) {
				const PatchSample &s = *chosen[i];
				int row = int(i) * copies;
				const int label = s.hand() ? 1 : 0;
				features.compute(image, s.box, out.rows.ptr<float>(row));
				out.labels[size_t(row++)] = label;
				if (augment.mirror) {
					const cv::Rect m(image.cols - s.box.x - s.box.width,
							 s.box.y, s.box.width, s.box.height);
					features.compute(flipped, m, out.rows.ptr<float>(row));
					out.labels[size_t(row++)] = label;
				}
				const std::uint32_t seed = sample_seed(s);
				for (int d = 0; d < augment.degraded; ++d) {
					degrade(image(s.box), seed, d, small, degraded);
					features.compute(
						degraded,
						cv::Rect(0, 0, degraded.cols, degraded.rows),
						out.rows.ptr<float>(row));
					out.labels[size_t(row++)] = label;
				}
			}
			const int d = ++done;
			if (progress && (d % 64 == 0 || d == images)) {
				const std::lock_guard<std::mutex> lock(progress_mutex);
				progress(double(d) / images);
			}
		}
	});
	for (const std::string &f : failures)
		if (!f.empty()) {
			if (error)
				*error = f;
			return false;
		}
	return true;
}

DetectionScore score_rows(const HandClassifier &classifier, const FeatureRows &rows)
{
	DetectionScore s;
	for (int i = 0; i < rows.rows.rows; ++i) {
		const bool hand = classifier.is_hand(rows.rows.ptr<float>(i));
		const bool truth = rows.labels[size_t(i)] == 1;
		if (hand && truth)
			++s.tp;
		else if (hand)
			++s.fp;
		else if (truth)
			++s.fn;
		else
			++s.tn;
	}
	return s;
}

} // namespace handtrack
