#include "handtrack/face_zone.hpp"

#include "handtrack/ellipse.hpp"
#include "handtrack/mask_fill.hpp"

#include <opencv2/imgproc.hpp>

namespace handtrack
{

FaceZone FaceZone::around(const cv::Rect &b, const BackgroundConfig &c)
{
	FaceZone z;
	z.box = b;
	z.face.cx = b.x + b.width / 2.0;
	z.face.cy = b.y + b.height / 2.0;
	z.face.alpha = c.face_zone_width * b.width / 2.0;
	z.face.beta = c.face_zone_height * b.height / 2.0;
	z.face.theta = 0.0;
	const int nw = cvRound(c.neck_zone_width * b.width);
	z.neck = cv::Rect(cvRound(z.face.cx - nw / 2.0), b.y + b.height, nw,
			  cvRound(c.neck_zone_height * b.height));
	return z;
}

bool FaceZone::contains(double x, double y) const
{
	return ellipse_distance(face, x, y) < 1.0 || neck.contains(cv::Point(int(x), int(y)));
}

void FaceZone::draw(cv::Mat &mask, Kernels kernels) const
{
	const cv::Point2d centre(face.cx, face.cy);
	const cv::Size2d axes(face.alpha, face.beta);
	if (kernels == Kernels::Fast)
		fill_ellipse(mask, cv::Point(centre), cv::Size(axes), 0);
	else
		cv::ellipse(mask, centre, axes, 0, 0, 360, cv::Scalar(255), cv::FILLED);
	cv::rectangle(mask, neck, cv::Scalar(255), cv::FILLED);
}

} // namespace handtrack
