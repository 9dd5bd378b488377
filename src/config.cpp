#include "handtrack/config.hpp"

namespace handtrack {

Config Config::thesis()
{
	// The member initialisers are the thesis' values (ALGORITHM.md section 1).
	Config c;
	c.preset = Preset::Thesis;
	return c;
}

Config Config::defaults()
{
	// Each departure from thesis() is measured with `handtrack eval`; the
	// reasons are in docs/ARCHITECTURE.md ("The default preset").
	Config c;
	c.preset = Preset::Default;
	c.processing_width = 320;

	c.face.detect_width = 320;
	c.face.detect_interval = 1;
	c.face.min_size_fraction = 0.08;
	c.face.hold_frames = 1 << 30;
	c.face.max_jump_widths = 0.75;
	c.face.max_centre_height = 0.6;

	c.skin.hue_bins = 30;
	c.skin.sat_bins = 32;
	c.skin.sample_radius_fraction = 0.3;
	c.skin.histogram_blur_sigma = 1.0;
	c.skin.threshold = 80;
	c.skin.model_update_rate = 0.3;
	c.skin.background_ratio = true;
	c.skin.ratio_prior = 0.0005;

	c.clusters.open_radius = 1;
	c.clusters.close_radius = 2;
	c.clusters.min_area_face_fraction = 0.05;

	c.background.require = BackgroundConfig::Require::Everywhere;
	c.tracking.keep_previous_hull = true;
	c.tracking.init_from_static_skin = true;
	c.tracking.init_max_side_widths = 2.5;
	c.tracking.init_max_above = 0.5;
	c.tracking.hand_end_of_arm = true;
	c.tracking.hand_length = 0.8;
	c.tracking.init = TrackingConfig::Init::FaceSides;
	c.tracking.ellipse_scale = 2.0;
	c.tracking.lost_after_frames = 1;
	return c;
}

bool Config::from_preset_name(std::string_view name, Config &out, std::string *error)
{
	if (name == "thesis") {
		out = thesis();
		return true;
	}
	if (name == "default") {
		out = defaults();
		return true;
	}
	if (error)
		*error = "unknown preset '" + std::string(name) + "' (expected thesis or default)";
	return false;
}

const char *preset_name(Preset p) { return p == Preset::Thesis ? "thesis" : "default"; }

} // namespace handtrack
