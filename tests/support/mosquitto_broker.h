// A real mosquitto broker for the mqtt tests: started on a free loopback
// port with its own config and persistence dir, stopped (SIGTERM, which saves
// its sessions) and started again on the same port. With a BrokerSecurity it
// also has a second listener that takes TLS and, if given, only clients with
// a certificate and a password; the first stays open for the test's own
// subscriber.
#pragma once

#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace gazed::test {

inline int free_loopback_port()
{
	const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
	sockaddr_in addr{};
	addr.sin_family = AF_INET;
	addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	addr.sin_port = 0;
	socklen_t len = sizeof(addr);
	int port = 0;
	if (::bind(fd, reinterpret_cast<sockaddr *>(&addr), sizeof(addr)) == 0 &&
	    ::getsockname(fd, reinterpret_cast<sockaddr *>(&addr), &len) == 0)
		port = ntohs(addr.sin_port);
	::close(fd);
	return port;
}

inline bool port_accepts(int port)
{
	const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
	sockaddr_in addr{};
	addr.sin_family = AF_INET;
	addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	addr.sin_port = htons(static_cast<uint16_t>(port));
	const bool ok = ::connect(fd, reinterpret_cast<sockaddr *>(&addr), sizeof(addr)) == 0;
	::close(fd);
	return ok;
}

struct BrokerSecurity {
	std::string ca_file;             // the CA that signed the client certificates
	std::string cert_file, key_file; // the broker's own
	bool require_certificate = false;
	std::string password_file;       // "": anonymous clients allowed
};

class MosquittoBroker {
public:
	static std::string binary()
	{
		for (const char *p : { "/usr/sbin/mosquitto", "/usr/bin/mosquitto" })
			if (::access(p, X_OK) == 0)
				return p;
		return "";
	}

	~MosquittoBroker() { stop(); }

	static std::string user_name()
	{
		const passwd *pw = ::getpwuid(::getuid());
		return pw ? pw->pw_name : "root";
	}

	// dir holds the config, the log and the persistence file. The config
	// is written on the first start; later starts reuse it and the ports.
	bool start(const std::string &dir, const BrokerSecurity *security = nullptr)
	{
		if (port_ == 0) {
			dir_ = dir;
			port_ = free_loopback_port();
			std::ofstream conf(dir_ + "/mosquitto.conf");
			// As root mosquitto would switch to its own user, which
			// cannot write this test's private dir.
			conf << "user " << user_name() << "\n"
			     << "persistence true\n"
			     << "persistence_location " << dir_ << "/\n"
			     << "log_dest file " << dir_ << "/mosquitto.log\n"
			     << "log_type all\n";
			if (security)
				conf << "per_listener_settings true\n";
			conf << "listener " << port_ << " 127.0.0.1\n"
			     << "allow_anonymous true\n";
			if (security) {
				secure_port_ = free_loopback_port();
				conf << "listener " << secure_port_ << " 127.0.0.1\n"
				     << "cafile " << security->ca_file << "\n"
				     << "certfile " << security->cert_file << "\n"
				     << "keyfile " << security->key_file << "\n"
				     << "require_certificate "
				     << (security->require_certificate ? "true" : "false") << "\n";
				if (security->password_file.empty())
					conf << "allow_anonymous true\n";
				else
					conf << "allow_anonymous false\n"
					     << "password_file " << security->password_file << "\n";
			}
		}
		pid_ = ::fork();
		if (pid_ == 0) {
			const std::string conf = dir_ + "/mosquitto.conf";
			const std::string bin = binary();
			::execl(bin.c_str(), bin.c_str(), "-c", conf.c_str(), static_cast<char *>(nullptr));
			::_exit(127);
		}
		for (int i = 0; i < 200; ++i) {
			if (port_accepts(port_) && (secure_port_ == 0 || port_accepts(secure_port_)))
				return true;
			int status = 0;
			if (::waitpid(pid_, &status, WNOHANG) == pid_) {
				pid_ = -1;
				return false;
			}
			std::this_thread::sleep_for(std::chrono::milliseconds(25));
		}
		return false;
	}

	void stop()
	{
		if (pid_ <= 0)
			return;
		::kill(pid_, SIGTERM);
		int status = 0;
		::waitpid(pid_, &status, 0);
		pid_ = -1;
	}

	int port() const { return port_; }
	int secure_port() const { return secure_port_; }
	const std::string &dir() const { return dir_; }

private:
	std::string dir_;
	int port_ = 0;
	int secure_port_ = 0;
	pid_t pid_ = -1;
};

} // namespace gazed::test
