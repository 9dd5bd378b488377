// Grey hand regions from the eval clips, for SIFT's tests and benchmark: frames 5, 20 and 35
// of every clip, a square around each labelled hand (eval/labels/NAME.csv) of a third of the
// frame's height, resized to a longer side of 96, 128 or 160 pixels in turn, as the learning
// stage's regions are at most learning.max_region = 160 pixels. Empty when the data is absent.
#pragma once

#include "test_data.hpp"

#include <opencv2/imgproc.hpp>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace handtrack::test
{

inline std::vector<cv::Mat> hand_crops()
{
	std::vector<cv::Mat> crops;
	const int sides[] = {96, 128, 160};
	for_eval_frames({5, 20, 35}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		std::ifstream labels(data_dir() / "eval/labels" / (clip + ".csv"));
		std::string line;
		std::getline(labels, line);
		while (std::getline(labels, line)) {
			std::replace(line.begin(), line.end(), ',', ' ');
			std::istringstream fields(line);
			int frame = -1, right_visible = 0, left_visible = 0;
			double rx = 0, ry = 0, lx = 0, ly = 0;
			fields >> frame >> rx >> ry >> right_visible >> lx >> ly >> left_visible;
			if (frame != index)
				continue;
			cv::Mat grey;
			cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
			const int side = std::max(48, bgr.rows / 3);
			for (int hand = 0; hand < 2; ++hand) {
				if ((hand == 0 ? right_visible : left_visible) == 0)
					continue;
				const double x = hand == 0 ? rx : lx, y = hand == 0 ? ry : ly;
				cv::Rect box(int(x) - side / 2, int(y) - side / 2, side, side);
				box &= cv::Rect(0, 0, grey.cols, grey.rows);
				if (box.width < 32 || box.height < 32)
					continue;
				const int target = sides[crops.size() % 3];
				const double f = double(target) / std::max(box.width, box.height);
				cv::Mat out;
				cv::resize(grey(box), out, cv::Size(), f, f,
					   f < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
				crops.push_back(out);
			}
			break;
		}
	});
	return crops;
}

} // namespace handtrack::test
