#include "handtrack/hand_detector.hpp"

#include "handtrack/data_files.hpp"

#include <cstdlib>

namespace handtrack
{

std::string default_model_path()
{
	if (const char *env = std::getenv("HANDTRACK_MODEL"); env && *env)
		return env;
	return shipped_file("models/hand_detector.yml.gz", HANDTRACK_DEFAULT_MODEL);
}

HandDetector::HandDetector(std::unique_ptr<HandClassifier> classifier, Kernels kernels)
    : classifier_(std::move(classifier)), features_(classifier_->features(), kernels),
      row_(std::size_t(features_.length()))
{
}

std::unique_ptr<HandDetector> HandDetector::load(const std::string &path, std::string *error,
						 Kernels kernels)
{
	auto classifier = HandClassifier::load(path.empty() ? default_model_path() : path, error);
	if (!classifier)
		return nullptr;
	return std::unique_ptr<HandDetector>(new HandDetector(std::move(classifier), kernels));
}

float HandDetector::score(const cv::Mat &bgr, const cv::Rect &box, double margin)
{
	cv::Rect r = box;
	if (margin > 0.0) {
		const int dx = int(std::lround(box.width * margin));
		const int dy = int(std::lround(box.height * margin));
		r = cv::Rect(box.x - dx, box.y - dy, box.width + 2 * dx, box.height + 2 * dy);
	}
	if (!features_.compute(bgr, r, row_.data()))
		return 0.0f;
	return classifier_->score(row_.data());
}

} // namespace handtrack
