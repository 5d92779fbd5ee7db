// A raw client of gazed's control socket for tests: bytes in as they are,
// the reply up to the connection's end (or timeout_ms of silence).
#pragma once

#include <cstdio>
#include <string>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace gazed::test {

// A connected socket to path, or -1.
inline int connect_control_socket(const std::string &path)
{
	sockaddr_un address = {};
	address.sun_family = AF_UNIX;
	std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", path.c_str());
	const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (::connect(fd, reinterpret_cast<sockaddr *>(&address), sizeof(address)) != 0) {
		::close(fd);
		return -1;
	}
	return fd;
}

inline std::string control_exchange(const std::string &path, const std::string &bytes,
				    int timeout_ms = 5000)
{
	const int fd = connect_control_socket(path);
	if (fd < 0)
		return "<no connection>";
	if (!bytes.empty())
		::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
	std::string reply;
	char buffer[4096];
	for (;;) {
		pollfd in = { fd, POLLIN, 0 };
		if (::poll(&in, 1, timeout_ms) <= 0)
			break;
		const ssize_t got = ::recv(fd, buffer, sizeof(buffer), 0);
		if (got <= 0)
			break;
		reply.append(buffer, std::size_t(got));
	}
	::close(fd);
	return reply;
}

} // namespace gazed::test
