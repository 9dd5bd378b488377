#include "overlay_sink.hpp"

#include "image_encoder.hpp"
#include "mjpeg_server.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace handtrack
{

namespace
{

std::string lower(std::string s)
{
	std::transform(s.begin(), s.end(), s.begin(),
		       [](unsigned char c) { return char(std::tolower(c)); });
	return s;
}

bool write_file(const std::string &path, const std::vector<unsigned char> &bytes,
		std::string *error)
{
	const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		*error = std::strerror(errno);
		return false;
	}
	std::size_t done = 0;
	while (done < bytes.size()) {
		const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0) {
			*error = n < 0 ? std::strerror(errno) : "short write";
			::close(fd);
			::unlink(path.c_str());
			return false;
		}
		done += std::size_t(n);
	}
	if (::close(fd) != 0) {
		*error = std::strerror(errno);
		::unlink(path.c_str());
		return false;
	}
	return true;
}

// frame-00000042.png per frame written; each appears whole (written under a hidden name, then
// renamed), so a reader never opens half a PNG. The oldest files it wrote are removed once
// there are more than `keep`; files already in the directory are never touched.
class PngDirectorySink final : public OverlaySink
{
public:
	PngDirectorySink(std::string directory, int every, int keep)
	    : directory_(std::move(directory)), every_(every), keep_(keep)
	{
	}

	// By sequence, not by frames tracked: frames the ring dropped do not stretch the interval.
	bool take(std::int64_t sequence) override
	{
		if (sequence < next_)
			return false;
		next_ = sequence + every_;
		return true;
	}

	void write(const cv::Mat &image, std::int64_t sequence) override
	{
		char name[40];
		std::snprintf(name, sizeof name, "frame-%08lld.png",
			      static_cast<long long>(sequence));
		const std::string path = directory_ + "/" + name;
		const std::string part = directory_ + "/." + name + ".part";
		std::string error;
		// Level 1: a third of the default level's time for a file a quarter larger.
		if (encode_png(image, 1, buffer_, &error) && write_file(part, buffer_, &error) &&
		    ::rename(part.c_str(), path.c_str()) != 0) {
			error = std::strerror(errno);
			::unlink(part.c_str());
		}
		if (!error.empty()) {
			// Once: a full disk would otherwise log at the frame rate.
			if (failed_++ == 0)
				std::fprintf(stderr,
					     "handtrackd: --overlay %s: cannot write %s: %s\n",
					     directory_.c_str(), name, error.c_str());
			return;
		}
		++written_;
		kept_.push_back(path);
		while (keep_ > 0 && kept_.size() > std::size_t(keep_)) {
			::unlink(kept_.front().c_str());
			kept_.pop_front();
		}
	}

	std::string describe() const override
	{
		std::string s = "PNG files into " + directory_;
		if (every_ > 1)
			s += ", one frame in " + std::to_string(every_);
		s += keep_ > 0 ? ", keeping the last " + std::to_string(keep_) : ", keeping all";
		return s;
	}

	std::string summary() const override
	{
		return std::to_string(written_) + " PNG file(s) written, " +
		       std::to_string(failed_) + " failed, " + std::to_string(kept_.size()) +
		       " kept in " + directory_;
	}

private:
	std::string directory_;
	int every_, keep_;
	std::int64_t next_ = 0; // the tracker thread's
	std::vector<unsigned char> buffer_;
	std::deque<std::string> kept_;
	std::int64_t written_ = 0, failed_ = 0;
};

class MjpegSink final : public OverlaySink
{
public:
	MjpegSink(std::unique_ptr<MjpegServer> server, std::string url, int quality)
	    : server_(std::move(server)), url_(std::move(url)), quality_(quality)
	{
		server_->start();
	}

	// Nothing is rendered while nobody watches.
	bool take(std::int64_t) override { return server_->viewers() > 0; }

	void write(const cv::Mat &image, std::int64_t) override
	{
		// A fresh buffer per image: viewers may still be sending the previous ones.
		auto jpeg = std::make_shared<std::vector<unsigned char>>();
		std::string error;
		if (encoder_.encode(image, quality_, *jpeg, &error))
			server_->publish(std::move(jpeg));
		else if (failed_++ == 0)
			std::fprintf(stderr, "handtrackd: --overlay %s: %s\n", url_.c_str(),
				     error.c_str());
	}

	std::string describe() const override
	{
		return "MJPEG stream at " + url_ + " (loopback only)";
	}

	std::string summary() const override
	{
		return std::to_string(server_->images_sent()) + " image(s) sent to " +
		       std::to_string(server_->viewers_served()) + " viewer(s), " +
		       std::to_string(server_->viewers_dropped()) + " stalled viewer(s) dropped";
	}

private:
	std::unique_ptr<MjpegServer> server_;
	std::string url_;
	int quality_;
	JpegEncoder encoder_; // the overlay thread's
	std::int64_t failed_ = 0;
};

} // namespace

bool parse_overlay_target(const std::string &text, OverlayTarget &target, std::string *error)
{
	const auto fail = [&](const std::string &why) {
		if (error)
			*error = "--overlay " + text + ": " + why;
		return false;
	};
	target = OverlayTarget{};
	if (text.empty())
		return fail("empty: give a directory or http://127.0.0.1:PORT");
	const std::size_t scheme_end = text.find("://");
	if (scheme_end == std::string::npos) {
		target.kind = OverlayTarget::Kind::Directory;
		target.directory = text;
		return true;
	}
	if (lower(text.substr(0, scheme_end)) != "http")
		return fail("only http:// is served (or give a directory)");
	target.kind = OverlayTarget::Kind::Http;
	const std::string rest = text.substr(scheme_end + 3);
	const std::size_t slash = rest.find('/');
	const std::string authority = rest.substr(0, slash);
	const std::string path = slash == std::string::npos ? "/" : rest.substr(slash);
	std::string host, port;
	if (!authority.empty() && authority[0] == '[') {
		const std::size_t close = authority.find(']');
		if (close == std::string::npos)
			return fail("unclosed '[' in the host");
		host = authority.substr(1, close - 1);
		if (close + 1 < authority.size()) {
			if (authority[close + 1] != ':')
				return fail("expected ':PORT' after the host");
			port = authority.substr(close + 2);
		}
	} else {
		const std::size_t colon = authority.rfind(':');
		host = authority.substr(0, colon);
		if (colon != std::string::npos)
			port = authority.substr(colon + 1);
	}
	host = lower(host);
	// The stream shows the signer: served to this machine alone, never to the network.
	if (host != "127.0.0.1" && host != "localhost" && host != "::1")
		return fail("the MJPEG stream is served on loopback only (127.0.0.1, localhost or "
			    "[::1]), not '" +
			    host + "'");
	if (port.empty())
		return fail("no port: give http://" + authority + ":PORT (0 picks a free one)");
	if (port.size() > 5 ||
	    !std::all_of(port.begin(), port.end(),
			 [](unsigned char c) { return std::isdigit(c) != 0; }) ||
	    std::stoi(port) > 65535)
		return fail("port '" + port + "' is not a number from 0 to 65535");
	if (path != "/" && path != "/stream")
		return fail("the stream is served at / or /stream, not " + path);
	target.host = host;
	target.ipv6 = host == "::1";
	target.port = std::stoi(port);
	return true;
}

std::unique_ptr<OverlaySink> open_overlay_sink(const OverlayOptions &options, bool *usage,
					       std::string *error)
{
	*usage = false;
	OverlayTarget target;
	if (!parse_overlay_target(options.target, target, error)) {
		*usage = true;
		return nullptr;
	}
	if (target.kind == OverlayTarget::Kind::Directory) {
		namespace fs = std::filesystem;
		std::error_code ec;
		fs::create_directories(target.directory, ec);
		if (!fs::is_directory(target.directory)) {
			*error = "--overlay " + target.directory +
				 (ec ? ": cannot create the directory: " + ec.message()
				     : ": not a directory");
			return nullptr;
		}
		if (::access(target.directory.c_str(), W_OK | X_OK) != 0) {
			*error = "--overlay " + target.directory +
				 ": cannot write there: " + std::strerror(errno);
			return nullptr;
		}
		return std::make_unique<PngDirectorySink>(target.directory, options.every,
							  options.keep);
	}
	MjpegServerOptions server_options;
	server_options.ipv6 = target.ipv6;
	server_options.port = target.port;
	std::string why;
	std::unique_ptr<MjpegServer> server = MjpegServer::create(server_options, &why);
	if (!server) {
		*error = "--overlay " + options.target + ": " + why;
		return nullptr;
	}
	const std::string host = target.ipv6 ? "[::1]" : target.host;
	const std::string url = "http://" + host + ":" + std::to_string(server->port()) + "/stream";
	return std::make_unique<MjpegSink>(std::move(server), url, options.jpeg_quality);
}

} // namespace handtrack
