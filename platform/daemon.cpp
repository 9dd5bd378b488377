#include "daemon.hpp"

#include "handtrack/protocol.hpp"
#include "handtrack/source.hpp"
#include "handtrack/tracker.hpp"

#include "capture_thread.hpp"
#include "frame_recorder.hpp"
#include "frame_ring.hpp"
#include "overlay_thread.hpp"
#include "publisher.hpp"
#include "systemd.hpp"

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

#include <pthread.h>
#include <sys/signalfd.h>

namespace handtrack
{

namespace
{

using Clock = std::chrono::steady_clock;

std::int64_t now_ns()
{
	return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
		.count();
}

// The tracker thread: takes the oldest waiting frame from the ring, tracks it, and posts the
// report. It ends once capture has finished and the ring is empty, then tells the publisher.
class TrackerThread
{
public:
	TrackerThread(std::unique_ptr<Tracker> tracker, FrameRing &ring,
		      const CaptureThread &capture, Publisher &publisher, std::string mode,
		      std::string source)
	    : tracker_(std::move(tracker)), ring_(ring), capture_(capture), publisher_(publisher),
	      mode_(std::move(mode)), source_(std::move(source))
	{
	}
	~TrackerThread() { join(); }

	void start()
	{
		thread_ = std::thread([this] { loop(); });
	}
	void join()
	{
		if (thread_.joinable())
			thread_.join();
	}

	std::int64_t frames() const { return frames_.load(std::memory_order_relaxed); }
	// Any thread: the next frame is tracked by this tracker (new parameters after SIGHUP).
	// It is made by the caller, so that one that cannot start is refused there and the
	// running one stays; the swap waits for the frame being tracked.
	void replace_tracker(std::unique_ptr<Tracker> tracker)
	{
		std::lock_guard<std::mutex> lock(replacement_mutex_);
		replacement_ = std::move(tracker);
		replaced_.store(true, std::memory_order_release);
	}
	// After SIGINT/SIGTERM: the frame being tracked is finished and published, the frames still
	// waiting in the ring are not. They are stale by then, and tracking them would hold up
	// the exit by a ring's worth of frames (over a second on a slow board or build).
	void stop_after_this_frame() { stop_now_.store(true, std::memory_order_relaxed); }
	// Grows on every turn of the loop (a frame, or a wait of at most 20 ms for one): a
	// tracker stuck inside a stage stops it, which the systemd watchdog is fed from.
	std::uint64_t heartbeat() const { return heartbeat_.load(std::memory_order_relaxed); }
	// Frames after the first over the time from the first report to the last, once the
	// thread has ended: the steady-state rate, start-up excluded.
	double fps_overall() const
	{
		const std::int64_t n = frames();
		return n > 1 && last_publish_ns_ > first_publish_ns_
			       ? double(n - 1) * 1e9 / double(last_publish_ns_ - first_publish_ns_)
			       : 0.0;
	}
	double fps() const { return fps_.load(std::memory_order_relaxed); }
	// Before start(); null (the default) costs one test per frame.
	void set_overlay(OverlayThread *overlay) { overlay_ = overlay; }

private:
	void loop()
	{
		ReportContext context;
		context.mode = mode_;
		for (;;) {
			heartbeat_.fetch_add(1, std::memory_order_relaxed);
			announce_source_changes();
			if (stop_now_.load(std::memory_order_relaxed))
				break;
			take_replacement();
			const FrameRing::Slot *slot = ring_.begin_read();
			if (slot == nullptr) {
				// Checked before the wait: a frame published just before capture
				// finished is still in the ring, and is taken on the next turn.
				const bool last = capture_.finished();
				if (!ring_.wait_read(std::chrono::milliseconds(20)) && last)
					break;
				continue;
			}
			// The report goes out before the frame's learning, which it does not
			// depend on (Tracker::process_deferring_learning); the slot is kept until
			// that learning, which may read the captured frame, is done.
			FrameResult result = tracker_->process_deferring_learning(slot->image);
			result.frame = slot->sequence;
			context.t_capture_ns = slot->timestamp_ns;
			if (overlay_ != nullptr && overlay_->take(result.frame))
				overlay_->offer(slot->image, result, tracker_->debug().skin,
						tracker_->clusters(), fps());

			// Exact and race-free, unlike reading the ring's counter now: the capture
			// thread numbers frames 0, 1, 2..., the ring drops only the oldest, so the
			// frames before this one that were not tracked are those not reported.
			context.dropped = result.frame - context.seq;
			context.t_publish_ns = now_ns();
			write_hands_report(result, context, line_);
			publisher_.post(line_);
			tracker_->finish_learning();
			ring_.end_read();
			++context.seq;
			frames_.store(context.seq, std::memory_order_relaxed);
			update_fps(context.t_publish_ns);
			if (context.seq == 1)
				first_publish_ns_ = context.t_publish_ns;
			last_publish_ns_ = context.t_publish_ns;
		}
		publisher_.finish();
	}

	void take_replacement()
	{
		if (!replaced_.load(std::memory_order_acquire))
			return;
		std::unique_ptr<Tracker> old;
		{
			std::lock_guard<std::mutex> lock(replacement_mutex_);
			old = std::move(tracker_);
			tracker_ = std::move(replacement_);
			replaced_.store(false, std::memory_order_relaxed);
		}
		// The old tracker is freed here, outside the lock, on the thread that used it.
	}

	// Watchers learn that the camera was lost, and that it is back, from this thread, so the
	// SOURCE line comes in order with the reports around it.
	void announce_source_changes()
	{
		const std::int64_t changes = capture_.source_changes();
		if (changes == source_changes_seen_)
			return;
		source_changes_seen_ = changes;
		const CaptureThread::SourceState state = capture_.source_state();
		SourceEvent e;
		e.live = state.live;
		e.source = source_;
		e.message = state.reason;
		e.losses = state.losses;
		publisher_.post(source_message(e));
		std::fprintf(stderr, "handtrackd: source %s%s%s\n",
			     state.live ? "live again" : "lost", state.live ? "" : ": ",
			     state.live ? "" : state.reason.c_str());
	}

	// Frames per second over the last window of reports.
	void update_fps(std::int64_t t)
	{
		const std::size_t n = times_.size();
		const std::int64_t oldest = times_[count_ % n];
		times_[count_ % n] = t;
		++count_;
		const std::size_t span = std::min<std::size_t>(count_, n) - 1;
		const std::int64_t first = count_ > n ? oldest : times_[0];
		if (span > 0 && t > first)
			fps_.store(double(span) * 1e9 / double(t - first),
				   std::memory_order_relaxed);
	}

	std::unique_ptr<Tracker> tracker_;
	std::mutex replacement_mutex_;
	std::unique_ptr<Tracker> replacement_; // guarded
	std::atomic<bool> replaced_{false};
	FrameRing &ring_;
	const CaptureThread &capture_;
	Publisher &publisher_;
	OverlayThread *overlay_ = nullptr;
	std::string mode_;
	std::string source_;
	std::string line_ = std::string(kMaxReportBytes, '\0'); // the report being written
	std::int64_t source_changes_seen_ = 0;
	std::thread thread_;
	std::atomic<std::int64_t> frames_{0};
	std::atomic<std::uint64_t> heartbeat_{0};
	std::atomic<bool> stop_now_{false};
	std::atomic<double> fps_{0.0};
	std::array<std::int64_t, 30> times_{};
	std::size_t count_ = 0;
	std::int64_t first_publish_ns_ = 0, last_publish_ns_ = 0;
};

// SIGINT, SIGTERM and SIGHUP arrive through a signalfd read by the publisher, so every thread
// must have them blocked; SIGPIPE is ignored (sends use MSG_NOSIGNAL, but a library might not).
class SignalBlock
{
public:
	SignalBlock()
	{
		sigemptyset(&set_);
		sigaddset(&set_, SIGINT);
		sigaddset(&set_, SIGTERM);
		sigaddset(&set_, SIGHUP);
		pthread_sigmask(SIG_BLOCK, &set_, &old_);
		std::signal(SIGPIPE, SIG_IGN);
		fd_.reset(::signalfd(-1, &set_, SFD_NONBLOCK | SFD_CLOEXEC));
	}
	~SignalBlock() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
	int fd() const { return fd_.get(); }

private:
	sigset_t set_, old_;
	UniqueFd fd_;
};

} // namespace

int run_daemon(const DaemonOptions &options)
{
	const auto started = Clock::now();
	// First of all: a thread started before this (OpenCV's pool, say) would take the signal
	// with its default action and kill the daemon without cleaning up.
	SignalBlock signals;
	if (options.cv_threads >= 0)
		cv::setNumThreads(options.cv_threads);
	std::string error;
	const cv::Size capture_size = options.capture_size;
	SourceHints hints;
	hints.size = capture_size; // a camera is asked for the profile's size first
	hints.buffers = options.camera_buffers;
	hints.fps = options.camera_fps;
	const auto open = [capture_size, hints](const std::string &uri, std::string *why) {
		return resized_source(open_source(uri, why, hints), capture_size);
	};
	std::unique_ptr<FrameSource> source = open(options.source, &error);
	if (!source) {
		std::fprintf(stderr, "handtrackd: --source %s: %s\n", options.source.c_str(),
			     error.c_str());
		return kExitFailure;
	}
	if (options.no_drop && !source->can_wait()) {
		std::fprintf(stderr, "handtrackd: --no-drop: source %s is live and cannot wait\n",
			     options.source.c_str());
		return kExitUsage;
	}
	std::unique_ptr<Tracker> tracker = Tracker::create(options.config, &error);
	if (!tracker) {
		std::fprintf(stderr, "handtrackd: cannot start the tracker: %s\n", error.c_str());
		return kExitFailure;
	}
	std::unique_ptr<OverlayThread> overlay;
	if (!options.overlay_target.empty()) {
		OverlayOptions overlay_options;
		overlay_options.target = options.overlay_target;
		overlay_options.every = options.overlay_every;
		overlay_options.keep = options.overlay_keep;
		bool usage = false;
		std::unique_ptr<OverlaySink> sink =
			open_overlay_sink(overlay_options, &usage, &error);
		if (!sink) {
			std::fprintf(stderr, "handtrackd: %s\n", error.c_str());
			return usage ? kExitUsage : kExitFailure;
		}
		std::fprintf(stderr, "handtrackd: overlay: %s\n", sink->describe().c_str());
		overlay = std::make_unique<OverlayThread>(std::move(sink), source->size());
	}

	std::string activation_error;
	const int activated = activated_socket(&activation_error);
	if (!activation_error.empty()) {
		std::fprintf(stderr, "handtrackd: %s\n", activation_error.c_str());
		return kExitFailure;
	}
	PublisherOptions publisher_options;
	publisher_options.listen_fd = activated;
	publisher_options.socket_path = options.socket_path;
	publisher_options.socket_group = options.socket_group;
	publisher_options.client_buffer_bytes = options.client_buffer_bytes;
	publisher_options.max_clients = options.max_clients;
	ListenError listen_error = ListenError::None;
	std::unique_ptr<Publisher> publisher =
		Publisher::create(publisher_options, listen_error, &error);
	if (!publisher) {
		std::fprintf(stderr, "handtrackd: %s\n", error.c_str());
		return listen_error == ListenError::InUse ? kExitSocketInUse : kExitFailure;
	}

	const std::string described = source->describe();
	const cv::Size size = source->size();
	const double source_fps = source->fps();
	FrameRing ring(options.ring_slots, size, CV_8UC3);
	CaptureOptions capture_options;
	capture_options.paced = !options.fast;
	capture_options.wait_for_tracker = options.no_drop;
	capture_options.max_frames = options.max_frames;
	capture_options.loop = options.loop;
	// --record: declared before the capture thread, which calls it, so that it outlives it.
	std::unique_ptr<FrameRecorder> recorder;
	if (!options.record_path.empty()) {
		RecordingHeader header;
		header.size = size;
		header.fps = source_fps;
		recorder = FrameRecorder::create(options.record_path, header, source->can_wait(),
						 &error);
		if (!recorder) {
			std::fprintf(stderr, "handtrackd: --record: %s\n", error.c_str());
			return kExitFailure;
		}
		capture_options.on_frame = [&r = *recorder](const cv::Mat &image,
							    const RecordedFrame &frame) {
			r.add(image, frame);
		};
	}
	const std::string uri = options.source;
	CaptureThread capture(std::move(source), ring, capture_options,
			      [uri, open](std::string *why) { return open(uri, why); });
	TrackerThread tracking(std::move(tracker), ring, capture, *publisher, options.mode,
			       described);
	if (overlay) {
		tracking.set_overlay(overlay.get());
		overlay->start();
	}

	std::fprintf(stderr,
		     "handtrackd %s: listening on %s; source %s (%dx%d, %.2f fps%s%s%s), mode %s, "
		     "preset %s\n",
		     HANDTRACK_VERSION,
		     activated >= 0 ? "the socket systemd passed (fd 3)"
				    : options.socket_path.c_str(),
		     described.c_str(), size.width, size.height, source_fps,
		     options.fast ? ", unpaced" : "", options.no_drop ? ", no drops" : "",
		     options.loop ? ", looping" : "", options.mode.c_str(), options.preset.c_str());
	tracking.start();
	if (options.wait_clients == 0)
		capture.start();
	else
		std::fprintf(stderr, "handtrackd: waiting for %d watching client(s) to start\n",
			     options.wait_clients);

	// What SIGHUP may change while running; the rest of options stays as started.
	Config running_config = options.config;
	int max_clients = options.max_clients;
	std::size_t client_buffer_bytes = options.client_buffer_bytes;
	std::int64_t config_reloads = 0, config_reload_failures = 0;
	const auto reload = [&] {
		if (!options.reload) {
			std::fprintf(stderr,
				     "handtrackd: SIGHUP: no --config file to reload, ignored\n");
			return;
		}
		DaemonOptions next;
		std::string why;
		if (!options.reload(next, &why)) {
			++config_reload_failures;
			std::fprintf(stderr,
				     "handtrackd: SIGHUP: %s; keeping the running configuration\n",
				     why.c_str());
			return;
		}
		// Config has no operator==; its description lists every parameter.
		const bool parameters_changed =
			next.config.describe() != running_config.describe() ||
			next.config.preset != running_config.preset;
		if (parameters_changed) {
			std::unique_ptr<Tracker> fresh = Tracker::create(next.config, &why);
			if (!fresh) {
				++config_reload_failures;
				std::fprintf(
					stderr,
					"handtrackd: SIGHUP: cannot start the tracker with the "
					"new parameters: %s; keeping the running configuration\n",
					why.c_str());
				return;
			}
			tracking.replace_tracker(std::move(fresh));
			running_config = next.config;
			std::fprintf(
				stderr,
				"handtrackd: SIGHUP: parameters changed (preset %s): the tracker "
				"starts afresh from the next frame\n",
				next.preset.c_str());
		}
		if (next.max_clients != max_clients)
			std::fprintf(stderr, "handtrackd: SIGHUP: max_clients %d -> %d\n",
				     max_clients, next.max_clients);
		if (next.client_buffer_bytes != client_buffer_bytes)
			std::fprintf(stderr, "handtrackd: SIGHUP: client_buffer %zu -> %zu\n",
				     client_buffer_bytes, next.client_buffer_bytes);
		max_clients = next.max_clients;
		client_buffer_bytes = next.client_buffer_bytes;
		publisher->set_client_limits(max_clients, client_buffer_bytes);
		++config_reloads;
		std::fprintf(stderr, "handtrackd: SIGHUP: configuration reloaded (%lld so far)\n",
			     static_cast<long long>(config_reloads));
	};
	auto status = [&] {
		StatusInfo s;
		s.source = described;
		s.mode = options.mode;
		s.fps = tracking.fps();
		s.frames = tracking.frames();
		s.drops = ring.dropped();
		s.uptime_s = std::chrono::duration<double>(Clock::now() - started).count();
		const CaptureThread::SourceState state = capture.source_state();
		s.source_live = state.live;
		s.source_losses = state.losses;
		const SourceCounters counts = capture.source_counters();
		s.camera_dropped = counts.camera_dropped;
		s.corrupt_frames = counts.corrupt;
		s.host_timestamps = counts.host_timestamps;
		s.config_reloads = config_reloads;
		s.config_reload_failures = config_reload_failures;
		return s;
	};
	bool signalled = false;
	const SystemdNotifier systemd = SystemdNotifier::from_environment();
	Publisher::Hooks hooks;
	hooks.on_stop = [&](int signo) {
		if (!signalled) {
			std::fprintf(stderr, "handtrackd: %s, stopping\n", strsignal(signo));
			systemd.notify("STOPPING=1");
		}
		signalled = true;
		capture.request_stop();
		tracking.stop_after_this_frame();
	};
	hooks.status = status;
	hooks.on_reload = reload;
	// systemd: READY once clients can connect and capture is under way; the watchdog is fed at
	// a third of its timeout, and only while the tracker thread still turns.
	std::uint64_t last_heartbeat = ~std::uint64_t(0);
	if (systemd.watchdog_timeout().count() > 0) {
		hooks.tick_interval =
			std::max(std::chrono::milliseconds(1),
				 std::chrono::duration_cast<std::chrono::milliseconds>(
					 systemd.watchdog_timeout() / 3));
		hooks.tick = [&] {
			const std::uint64_t beat = tracking.heartbeat();
			if (beat != last_heartbeat)
				systemd.notify("WATCHDOG=1");
			last_heartbeat = beat;
		};
	}
	systemd.notify("READY=1\nSTATUS=tracking " + described);
	hooks.watchers_needed = options.wait_clients;
	hooks.on_watchers = [&] { capture.start(); };
	publisher->run(signals.fd(), hooks);

	systemd.notify("STOPPING=1");
	capture.request_stop();
	capture.join();
	tracking.join();
	if (overlay) {
		overlay->stop();
		std::fprintf(stderr,
			     "handtrackd: overlay: %lld frame(s) rendered, %lld skipped; %s\n",
			     static_cast<long long>(overlay->rendered()),
			     static_cast<long long>(overlay->skipped()),
			     overlay->sink().summary().c_str());
	}
	const std::string capture_error = capture.error();
	std::fprintf(
		stderr,
		"handtrackd: %lld frames captured, %lld tracked (%.1f fps from the first "
		"report to the last), %lld dropped, %lld bad, %lld slow clients dropped, "
		"%lld lost by the camera, %lld corrupt, source lost %lld time(s), %lld left "
		"untracked at the signal\n",
		static_cast<long long>(capture.captured()),
		static_cast<long long>(tracking.frames()), tracking.fps_overall(),
		static_cast<long long>(ring.dropped()),
		static_cast<long long>(capture.bad_frames()),
		static_cast<long long>(publisher->slow_clients_dropped()),
		static_cast<long long>(capture.source_counters().camera_dropped),
		static_cast<long long>(capture.source_counters().corrupt),
		static_cast<long long>(capture.source_state().losses),
		static_cast<long long>(capture.captured() - tracking.frames() - ring.dropped()));
	std::string record_error;
	if (recorder) {
		const bool recorded = recorder->finish(&record_error);
		std::fprintf(
			stderr, "handtrackd: %lld frames recorded to %s, %lld left out%s%s\n",
			static_cast<long long>(recorder->recorded()), options.record_path.c_str(),
			static_cast<long long>(recorder->not_recorded()),
			recorded ? "" : "; the recording is incomplete: ", record_error.c_str());
	}
	publisher.reset(); // closes the clients and removes the socket file
	if (!record_error.empty())
		return kExitFailure;
	if (!capture_error.empty()) {
		std::fprintf(stderr, "handtrackd: %s\n", capture_error.c_str());
		return kExitFailure;
	}
	return kExitOk;
}

} // namespace handtrack
