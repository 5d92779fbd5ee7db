// Runs a command line through the shell for the integration tests, capturing
// its exit code, stdout and stderr.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace gazed::test {

struct CommandResult {
	int exit_code = -1;
	std::string out;
	std::string err;
};

inline std::string read_file(const std::string &path)
{
	std::ifstream file(path, std::ios::binary);
	std::ostringstream s;
	s << file.rdbuf();
	return s.str();
}

inline CommandResult run_command(const std::string &command)
{
	char out_path[] = "/tmp/gazed-test-out-XXXXXX";
	char err_path[] = "/tmp/gazed-test-err-XXXXXX";
	::close(mkstemp(out_path));
	::close(mkstemp(err_path));
	const std::string full = command + " >" + out_path + " 2>" + err_path + " </dev/null";
	const int status = std::system(full.c_str());
	CommandResult result;
	result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
	result.out = read_file(out_path);
	result.err = read_file(err_path);
	std::remove(out_path);
	std::remove(err_path);
	return result;
}

inline std::string make_temp_dir()
{
	char path[] = "/tmp/gazed-test-XXXXXX";
	return mkdtemp(path) ? path : "/tmp";
}

} // namespace gazed::test
