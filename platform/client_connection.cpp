#include "client_connection.hpp"

#include "handtrack/protocol.hpp"

#include <cerrno>

#include <sys/socket.h>

namespace handtrack
{

ClientConnection::ClientConnection(UniqueFd fd, std::size_t output_limit)
    : fd_(std::move(fd)), limit_(output_limit)
{
	in_.reserve(kMaxRequestBytes + 1);
	out_.reserve(output_limit);
}

void ClientConnection::close()
{
	fd_.reset();
	watching = false;
	in_.clear();
	out_.clear();
	sent_ = 0;
	skipping_ = false;
}

bool ClientConnection::read_requests(const std::function<void(std::string_view)> &on_line)
{
	char chunk[4096];
	for (;;) {
		const ssize_t n = ::recv(fd_.get(), chunk, sizeof chunk, 0);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0)
			return errno == EAGAIN || errno == EWOULDBLOCK;
		if (n == 0)
			return false;
		for (ssize_t i = 0; i < n; ++i) {
			const char c = chunk[i];
			if (c == '\n') {
				if (!skipping_)
					on_line(in_);
				if (!fd_)
					return false; // the answer dropped this client
				in_.clear();
				skipping_ = false;
			} else if (!skipping_) {
				in_.push_back(c);
				if (in_.size() > kMaxRequestBytes) {
					// Answer now: waiting for the "\n" of an endless line would
					// let one client hold the buffer forever.
					on_line(in_);
					if (!fd_)
						return false;
					in_.clear();
					skipping_ = true;
				}
			}
		}
	}
}

bool ClientConnection::queue(std::string_view text)
{
	if (pending() + text.size() > limit_)
		return false;
	if (out_.size() + text.size() > out_.capacity()) {
		// Slide the unsent tail to the front instead of growing past the reservation.
		out_.erase(0, sent_);
		sent_ = 0;
	}
	out_.append(text);
	return true;
}

bool ClientConnection::flush()
{
	while (pending() > 0) {
		const ssize_t n = ::send(fd_.get(), out_.data() + sent_, pending(),
					 MSG_NOSIGNAL | MSG_DONTWAIT);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0)
			return errno == EAGAIN || errno == EWOULDBLOCK;
		sent_ += static_cast<std::size_t>(n);
		sent_whole_lines_ = out_[sent_ - 1] == '\n';
	}
	out_.clear();
	sent_ = 0;
	return true;
}

void ClientConnection::send_last(std::string_view text)
{
	if (!sent_whole_lines_)
		return;
	(void)::send(fd_.get(), text.data(), text.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

} // namespace handtrack
