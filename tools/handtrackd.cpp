// handtrackd: the two-hand tracking daemon. Reads a source on a capture thread, tracks on a
// tracker thread, and publishes protocol v1 (docs/PROTOCOL.md) on a UNIX socket.
#include "handtrack/config.hpp"
#include "handtrack/profile.hpp"

#include "daemon.hpp"
#include "daemon_config.hpp"
#include "frame_ring.hpp"
#include "libcamera_source.hpp"
#include "unix_socket.hpp"
#include "v4l2_camera.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <set>
#include <type_traits>
#include <variant>

#ifdef __GLIBC__
#include <malloc.h>
#endif

using namespace handtrack;

namespace
{

void print_devices()
{
	const std::vector<V4l2DeviceInfo> devices = list_v4l2_devices();
	std::printf("V4L2 capture devices:%s\n", devices.empty() ? " none" : "");
	for (const V4l2DeviceInfo &d : devices) {
		std::printf("  v4l2:%s  %s (%s, %s)%s\n", d.path.c_str(), d.card.c_str(),
			    d.driver.c_str(), d.bus.c_str(),
			    d.streaming ? "" : "  no streaming I/O");
		for (const V4l2FormatInfo &f : d.formats) {
			const auto &known = supported_fourccs();
			const bool converted =
				std::find(known.begin(), known.end(), f.fourcc) != known.end();
			std::printf("    %-4s %s%s\n", fourcc_to_string(f.fourcc).c_str(),
				    f.description.c_str(), converted ? "" : "  (not converted)");
			if (f.stepwise && f.sizes.size() == 2) {
				std::printf("      %dx%d to %dx%d in steps of %dx%d\n",
					    f.sizes[0].size.width, f.sizes[0].size.height,
					    f.sizes[1].size.width, f.sizes[1].size.height,
					    f.step.width, f.step.height);
				continue;
			}
			for (const V4l2SizeInfo &s : f.sizes) {
				std::string rates;
				for (double r : s.rates) {
					char buffer[32];
					std::snprintf(buffer, sizeof buffer, "%s%g",
						      rates.empty() ? "" : " ", r);
					rates += buffer;
				}
				std::printf("      %dx%d%s%s%s\n", s.size.width, s.size.height,
					    rates.empty() ? "" : " @ ", rates.c_str(),
					    rates.empty() ? "" : " fps");
			}
		}
	}
	const std::vector<std::string> cameras = list_libcamera_cameras();
	std::printf("libcamera cameras:%s\n", cameras.empty() ? " none" : "");
	for (const std::string &c : cameras)
		std::printf("  libcamera:%s\n", c.c_str());
}

// Each option of the table as a command-line option, bound to its member of values.
void add_table_options(CLI::App &app, DaemonOptions &values)
{
	for (const DaemonOption &o : daemon_options()) {
		std::string flag = std::string("--") + o.key;
		std::replace(flag.begin(), flag.end(), '_', '-');
		std::visit(
			[&](auto member) {
				auto &target = values.*member;
				using T = std::remove_reference_t<decltype(target)>;
				if constexpr (std::is_same_v<T, bool>) {
					app.add_flag(flag, target, o.help);
				} else if constexpr (std::is_same_v<T, std::string>) {
					CLI::Option *opt = app.add_option(flag, target, o.help);
					if (!o.choices.empty())
						opt->capture_default_str();
				} else {
					CLI::Option *opt = app.add_option(flag, target, o.help);
					opt->check(CLI::Range(T(o.lo), T(o.hi)));
					// A default outside the range means "unset" (OpenCV's
					// threads, the profile's buffers): not worth showing.
					if (std::int64_t(target) >= o.lo &&
					    std::int64_t(target) <= o.hi)
						opt->capture_default_str();
				}
			},
			o.member);
	}
}

// The options given on the command line, from CLI11's counts.
std::set<std::string> given_options(const CLI::App &app)
{
	std::set<std::string> given;
	for (const DaemonOption &o : daemon_options()) {
		std::string flag = std::string("--") + o.key;
		std::replace(flag.begin(), flag.end(), '_', '-');
		if (app.count(flag) > 0)
			given.insert(o.key);
	}
	return given;
}

// --check-config: the file alone, as the daemon would read it at start.
int check_config(const std::string &path)
{
	DaemonSettings s;
	Profile profile;
	DaemonOptions unused;
	std::string error;
	if (!load_daemon_config(path, s, &error) || !check_system_settings(s, &profile, &error) ||
	    !resolve_settings(s, s.values.profile.empty() ? nullptr : &profile, unused, &error)) {
		std::fprintf(stderr, "%s\n", error.c_str());
		return kExitUsage;
	}
	std::printf("%s: ok\n", path.c_str());
	return kExitOk;
}

// glibc's malloc set for a daemon whose memory is its board's budget (docs/results/
// performance.md, "The daemon: latency and memory"). A fixed mmap threshold: glibc raises it to
// the size of each large block freed (up to 32 MB), so that once the model loader freed its
// buffers every frame-sized buffer came from the arena and stayed there after it was freed; a
// block of 128 KiB or more (a frame, a mask) is mapped and given back when freed. The arenas
// stay glibc's: one arena took off 1 MB of phone-mid DTL's peak (42.5 against 43.4 MB), but it
// serialised the publisher's allocations for 64 clients against the other threads, and the
// load test's ratio fell from about 0.96 to 0.87-0.92, under its 0.95 floor.
void tune_malloc()
{
#ifdef __GLIBC__
	mallopt(M_MMAP_THRESHOLD, 128 * 1024);
#endif
}

} // namespace

int main(int argc, char **argv)
{
	tune_malloc();
	CLI::App app{"handtrackd " HANDTRACK_VERSION
		     ": track the signer's RIGHT and LEFT hand and publish both over a UNIX "
		     "socket (newline-delimited JSON, docs/PROTOCOL.md)"};
	app.set_version_flag("--version", "handtrackd " HANDTRACK_VERSION);
	app.footer("Exit status: 0 done (stream ended, --frames reached, SIGINT/SIGTERM), "
		   "1 the source or tracker failed, 2 a bad option or config file, 3 a running "
		   "daemon owns the socket.\nSIGHUP reloads --config FILE (README, "
		   "\"Configuration\").\nTry: handtrack watch --socket PATH");

	DaemonSettings cli;
	std::string config_path, check_path;
	app.add_option("--config", config_path,
		       "Read the options from this TOML file (config/handtrackd.toml documents "
		       "every key); options given here override it, also after SIGHUP reloads it");
	app.add_option("--check-config", check_path,
		       "Check a config file (keys, types, ranges, the profile) and exit: 0 and "
		       "\"FILE: ok\", or 2 and the error");
	bool list_devices = false;
	app.add_flag("--list-devices", list_devices,
		     "List the V4L2 capture devices (formats, sizes, rates) and libcamera "
		     "cameras, then exit");
	add_table_options(app, cli.values);
	app.add_option("--set", cli.parameters,
		       "Override one parameter, KEY=VALUE (repeatable; handtrack config lists "
		       "them)");

	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		const int code = app.exit(e);
		return code == 0 ? kExitOk : kExitUsage;
	}

	if (list_devices) {
		print_devices();
		return kExitOk;
	}
	if (!check_path.empty())
		return check_config(check_path);
	cli.given = given_options(app);

	std::string error;
	DaemonSettings settings = cli;
	if (!config_path.empty()) {
		DaemonSettings file;
		if (!load_daemon_config(config_path, file, &error)) {
			std::fprintf(stderr, "handtrackd: %s\n", error.c_str());
			return kExitUsage;
		}
		settings = merge_settings(file, cli);
	}
	Profile profile;
	DaemonOptions o;
	const bool profiled = !settings.values.profile.empty();
	if (!check_system_settings(settings, &profile, &error) ||
	    !resolve_settings(settings, profiled ? &profile : nullptr, o, &error)) {
		std::fprintf(stderr, "handtrackd: %s\n", error.c_str());
		return kExitUsage;
	}
	if (o.socket_path.empty())
		o.socket_path = default_socket_path(&error);
	if (o.socket_path.empty()) {
		std::fprintf(stderr, "handtrackd: %s\n", error.c_str());
		return kExitUsage;
	}
	if (settings.given.count("source") == 0) {
		o.source = first_camera_uri();
		if (o.source.empty()) {
			// A daemon without a camera still serves the scene, and should not stop
			// after ten seconds of it.
			o.source = "synthetic";
			o.loop = true;
			std::fprintf(stderr,
				     "handtrackd: no --source and no camera found: using the "
				     "synthetic scene, looping\n");
		} else {
			std::fprintf(stderr,
				     "handtrackd: no --source: using the first camera, %s\n",
				     o.source.c_str());
		}
	}
	if (!config_path.empty()) {
		// SIGHUP: the file read again under the same command line; what only a restart
		// can change is kept as it runs, and said so.
		o.reload = [config_path, cli, settings, profiled, profile](DaemonOptions &next,
									   std::string *why) {
			DaemonSettings file;
			if (!load_daemon_config(config_path, file, why))
				return false;
			DaemonSettings merged = merge_settings(file, cli);
			for (const std::string &key : keep_restart_options(settings, merged))
				std::fprintf(
					stderr,
					"handtrackd: %s: %s changed: takes effect on restart\n",
					config_path.c_str(), key.c_str());
			return resolve_settings(merged, profiled ? &profile : nullptr, next, why);
		};
	}
	return run_daemon(o);
}
