// Inside the kernel lab: the real gazed binary driving gpio-sim lines through
// its gpiod: backend. Makes a gpio-sim chip in configfs (8 lines: 0
// "gazed_pulse", 1 "gazed_level", 2 "gazed_button"), runs gazed on it, and
// checks from the outside, through the sim's sysfs attributes:
//   pulse   gazed pulses line 0 on "face" over the bundled replay; the
//           line's sysfs value is sampled in a tight loop and the pulse width
//           measured; line 1 follows "face" and is inactive after exit
//   button  presses (with contact bounce) and a glitch driven through the
//           sim's pull attribute reach gazed debounced: counted and logged
//   held    a line this program holds (consumer "lab-holder"), a missing
//           chip and a bad offset make gazed exit 6 with errors naming them
//   gesture gazed with the caller's CONFIG (its pulse_line "gpiod:gazed_pulse",
//           e.g. pulse_field = "gesture.blink"): exactly one pulse of WIDTH_MS
//           on line 0, measured; the edges (CLOCK_MONOTONIC ns) go to
//           OUT_DIR/edges.txt, gazed's results and log to OUT_DIR, for the
//           caller to line them up with the frames (gazed_blink_check.sh)
// Usage: gazed-gpio-sim-check pulse|button|held GAZED REPLAY
//        gazed-gpio-sim-check gesture GAZED CONFIG OUT_DIR WIDTH_MS
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <sched.h>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <gpiod.h>
#include <signal.h>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <time.h>
#include <unistd.h>
#include <vector>

namespace {

const char *g_mode = "?";
int g_failures = 0;

void fail(const std::string &what)
{
	std::printf("FAIL gpio-%s: %s\n", g_mode, what.c_str());
	std::fflush(stdout);
	++g_failures;
}

void note(const std::string &what)
{
	std::printf("  %s\n", what.c_str());
	std::fflush(stdout);
}

std::int64_t now_ns()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void sleep_ms(double ms)
{
	std::this_thread::sleep_for(std::chrono::microseconds(std::int64_t(ms * 1000)));
}

bool write_text(const std::string &path, const std::string &text)
{
	std::ofstream file(path);
	file << text;
	file.flush();
	if (!file) {
		fail("cannot write '" + text + "' to " + path + ": " + std::strerror(errno));
		return false;
	}
	return true;
}

std::string read_text(const std::string &path)
{
	std::ifstream file(path);
	std::string text;
	std::getline(file, text);
	return text;
}

std::string read_all(const std::string &path)
{
	std::ifstream file(path);
	std::ostringstream text;
	text << file.rdbuf();
	return text.str();
}

// A gpio-sim device with one bank of 8 lines, made live through configfs and
// removed again on destruction.
struct SimChip {
	std::string cfg;
	std::string chip;   // gpiochipN
	std::string dev;    // gpio-sim.N
	std::string sysfs;  // /sys/devices/platform/DEV/CHIP
	bool live = false;

	bool create()
	{
		cfg = "/sys/kernel/config/gpio-sim/gazed-lab-" + std::to_string(getpid());
		if (mkdir(cfg.c_str(), 0755) != 0 || mkdir((cfg + "/bank0").c_str(), 0755) != 0) {
			fail("cannot create " + cfg + "/bank0 (gpio-sim loaded, configfs mounted?): " +
			     std::strerror(errno));
			return false;
		}
		if (!write_text(cfg + "/bank0/num_lines", "8"))
			return false;
		const char *names[] = { "gazed_pulse", "gazed_level", "gazed_button" };
		for (int i = 0; i < 3; ++i) {
			const std::string line = cfg + "/bank0/line" + std::to_string(i);
			if (mkdir(line.c_str(), 0755) != 0 || !write_text(line + "/name", names[i]))
				return false;
		}
		if (!write_text(cfg + "/live", "1"))
			return false;
		live = true;
		chip = read_text(cfg + "/bank0/chip_name");
		dev = read_text(cfg + "/dev_name");
		sysfs = "/sys/devices/platform/" + dev + "/" + chip;
		note("gpio-sim " + dev + ": /dev/" + chip + ", lines at " + sysfs + "/sim_gpioK");
		return !chip.empty();
	}
	std::string value_path(int line) const { return sysfs + "/sim_gpio" + std::to_string(line) + "/value"; }
	std::string pull_path(int line) const { return sysfs + "/sim_gpio" + std::to_string(line) + "/pull"; }
	~SimChip()
	{
		if (cfg.empty())
			return;
		if (live)
			write_text(cfg + "/live", "0");
		for (int i = 0; i < 3; ++i)
			rmdir((cfg + "/bank0/line" + std::to_string(i)).c_str());
		rmdir((cfg + "/bank0").c_str());
		rmdir(cfg.c_str());
	}
};

struct Gazed {
	pid_t pid = -1;
	std::string log;

	bool start(const std::string &gazed, const std::vector<std::string> &args, const std::string &log_path)
	{
		log = log_path;
		pid = fork();
		if (pid == 0) {
			const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
			dup2(fd, 2);
			std::vector<char *> argv;
			argv.push_back(const_cast<char *>(gazed.c_str()));
			for (const std::string &a : args)
				argv.push_back(const_cast<char *>(a.c_str()));
			argv.push_back(nullptr);
			execv(gazed.c_str(), argv.data());
			_exit(127);
		}
		return pid > 0;
	}
	// Exit code, or -1 on a timeout (then killed), -2 on a signal.
	int wait_exit(double timeout_s)
	{
		const std::int64_t until = now_ns() + std::int64_t(timeout_s * 1e9);
		int status = 0;
		while (now_ns() < until) {
			const pid_t r = waitpid(pid, &status, WNOHANG);
			if (r == pid) {
				pid = -1;
				return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
			}
			sleep_ms(20);
		}
		kill(pid, SIGKILL);
		waitpid(pid, &status, 0);
		pid = -1;
		return -1;
	}
	bool running() const { return pid > 0 && waitpid(pid, nullptr, WNOHANG) == 0; }
	bool wait_log(const std::string &text, double timeout_s) const
	{
		const std::int64_t until = now_ns() + std::int64_t(timeout_s * 1e9);
		while (now_ns() < until) {
			if (read_all(log).find(text) != std::string::npos)
				return true;
			if (!running())
				return read_all(log).find(text) != std::string::npos;
			sleep_ms(50);
		}
		return false;
	}
	void tail() const
	{
		std::istringstream lines(read_all(log));
		std::vector<std::string> all;
		for (std::string line; std::getline(lines, line);)
			all.push_back(line);
		for (std::size_t i = all.size() > 8 ? all.size() - 8 : 0; i < all.size(); ++i)
			note("log: " + all[i]);
	}
	~Gazed()
	{
		if (pid > 0) {
			kill(pid, SIGKILL);
			waitpid(pid, nullptr, 0);
		}
	}
};

// Under $TMPDIR: the lab points it at the writable run dir (a tree under
// /tmp keeps the host's read-only /tmp visible in the guest).
std::string temp_dir()
{
	const char *tmp = std::getenv("TMPDIR");
	std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/gazed-gpio-lab.XXXXXX";
	const char *dir = mkdtemp(pattern.data());
	return dir ? dir : (tmp && *tmp ? tmp : "/tmp");
}

std::string log_line_with(const std::string &log, const std::string &text)
{
	const std::size_t at = log.find(text);
	if (at == std::string::npos)
		return "";
	const std::size_t start = log.rfind('\n', at) == std::string::npos ? 0 : log.rfind('\n', at) + 1;
	return log.substr(start, log.find('\n', at) - start);
}

// Under emulation a detection with upsampling takes many seconds; the eye
// stage needs trained models this check does not depend on.
const std::string kQuick = "[tracker]\ndetector_upsample = 0\n[eyes]\nenabled = false\n";

constexpr double kPulseWidthMs = 100.0;
constexpr double kToleranceMs = 15.0;

// The gesture mode runs minutes of the eye stage on both guest CPUs under
// TCG: a hand run on a loaded host saw the release land late (134.5 ms on
// the line for 100, gazed's own midpoints 108.6 ms). The width's precision
// is the pulse mode's to hold (kToleranceMs); here a late release is allowed
// up to this much, still one press for whatever reads the switch, and an
// early one is not.
constexpr double kGestureLateMs = 100.0;
constexpr double kGestureOwnMs = 50.0;

// t: when the first read that shows the new value returned; gap: since the
// read before it began (a read reports the value at some instant inside
// it), the uncertainty of the edge's time.
struct Edge {
	std::int64_t t;
	char v;
	std::int64_t gap;
};

struct Sampling {
	std::vector<Edge> edges;
	std::int64_t max_gap = 0;
	std::uint64_t samples = 0;
	bool level_seen_high = false;
	int code = -1; // gazed's exit code; -1 not finished within the timeout, -2 a signal
};

char sample(int fd)
{
	char c = '?';
	return pread(fd, &c, 1, 0) == 1 ? c : '?';
}

// Samples the sysfs value of a line (and, when level_fd >= 0, whether a
// second one was ever high) until gazed exits. The sampler runs real-time,
// below gazed's pulse thread (SCHED_FIFO 10) and above everything else, so
// that gazed's model load and frame work do not leave gaps in the samples.
// Not realtime (it shares its CPU with everything else) for minutes-long runs
// beside the USB gadget: with the real-time busy loop there, 30 to 63 of 132
// HID gadget reports were dropped in 3 runs (the host side fetched them late;
// 0 dropped, edges within 0.2 ms, in one SCHED_OTHER run); sleeping 0.2 ms
// between samples instead left gaps of 50 ms at the edges.
Sampling sample_until_exit(Gazed &run, int value_fd, int level_fd, double timeout_s, bool realtime)
{
	Sampling s;
	s.edges.reserve(1024);
	sched_param param{};
	param.sched_priority = 5;
	if (realtime && sched_setscheduler(0, SCHED_FIFO, &param) != 0)
		note(std::string("sampler stays SCHED_OTHER: ") + std::strerror(errno));
	char last = '0';
	std::int64_t previous_start = now_ns();
	int status = 0;
	const std::int64_t until = now_ns() + std::int64_t(timeout_s * 1e9);
	for (;;) {
		const std::int64_t start = now_ns();
		const char v = sample(value_fd);
		const std::int64_t t = now_ns();
		++s.samples;
		s.max_gap = std::max(s.max_gap, t - previous_start);
		if (v != last && (v == '0' || v == '1')) {
			s.edges.push_back({ t, v, t - previous_start });
			last = v;
		}
		previous_start = start;
		if ((s.samples & 255) == 0) {
			if (level_fd >= 0 && !s.level_seen_high && sample(level_fd) == '1')
				s.level_seen_high = true;
			const pid_t r = waitpid(run.pid, &status, WNOHANG);
			if (r == run.pid) {
				run.pid = -1;
				s.code = WIFEXITED(status) ? WEXITSTATUS(status) : -2;
				break;
			}
			if (t > until) {
				fail("gazed did not finish within " + std::to_string(int(timeout_s)) + " s");
				break;
			}
		}
	}
	param.sched_priority = 0;
	sched_setscheduler(0, SCHED_OTHER, &param);
	note("sampled line 0 " + std::to_string(s.samples) + " times, longest gap " +
	     std::to_string(double(s.max_gap) * 1e-6) + " ms; " + std::to_string(s.edges.size()) + " edges");
	return s;
}

struct Pulses {
	int count = 0;
	double mean_ms = 0.0;
	double worst_gap_ms = 0.0; // the largest sampling uncertainty of an edge
	std::string widths;        // "100.1, 99.8" ms
};

// The pulses among the edges, each width checked against target_ms: at most
// early_ms short of it and late_ms over it, plus twice the sampling
// uncertainty; gazed's own count and mean (its summary line "N pulses (width
// ... mean M ... set() up to S ms") must agree with them, the mean within
// own_ms plus twice the sampling uncertainty plus S. gazed times the
// midpoints of its set() calls and the line changes somewhere inside them,
// so each edge is off by up to half a call; under TCG a call takes
// milliseconds when the host preempts the vCPU (CI saw gazed's 102.49 ms
// against 106.91 on the line; a run here, set() up to 7.76 ms). For the
// same reason a pulse may be late by twice S beyond late_ms: gazed times the
// end from the rise call's return, and the fall call is as slow.
Pulses measure_pulses(const std::vector<Edge> &edges, double target_ms, double early_ms,
		      double late_ms, const std::string &log, double own_ms)
{
	Pulses p;
	const std::string self = log_line_with(log, " pulses (width");
	// The number after a label in gazed's summary line.
	const auto number_after = [&self](const std::string &label, double &value) {
		const std::size_t at = self.find(label);
		value = at == std::string::npos ? 0.0 : std::atof(self.c_str() + at + label.size());
		return at != std::string::npos;
	};
	double own = 0.0, set_ms = 0.0;
	const bool has_mean = number_after("mean ", own);
	const bool has_set = number_after("set() up to ", set_ms);
	const bool self_complete = has_mean && has_set;
	double shortest = target_ms, longest = target_ms, sum = 0.0;
	for (std::size_t i = 0; i + 1 < edges.size(); i += 2) {
		if (edges[i].v != '1' || edges[i + 1].v != '0') {
			fail("edges out of order at " + std::to_string(i));
			break;
		}
		const double width = double(edges[i + 1].t - edges[i].t) * 1e-6;
		p.widths += (p.widths.empty() ? "" : ", ") + std::to_string(width);
		shortest = std::min(shortest, width);
		longest = std::max(longest, width);
		p.worst_gap_ms = std::max({ p.worst_gap_ms, double(edges[i].gap) * 1e-6,
					    double(edges[i + 1].gap) * 1e-6 });
		sum += width;
		++p.count;
	}
	p.mean_ms = p.count ? sum / p.count : 0.0;
	if (edges.size() % 2 != 0)
		fail("line 0 left active at the end");
	// Under emulation on a loaded host the guest loses whole time slices:
	// what the sampler cannot see, it cannot hold against gazed.
	const double slack = p.worst_gap_ms * 2.0;
	if (p.count > 0 &&
	    (target_ms - shortest > early_ms + slack || longest - target_ms > late_ms + slack + 2.0 * set_ms))
		fail("pulse widths " + p.widths + " ms: outside the configured " + std::to_string(target_ms) +
		     " ms -" + std::to_string(early_ms) + "/+" + std::to_string(late_ms) +
		     " (+ twice the sampling uncertainty " + std::to_string(p.worst_gap_ms) +
		     " ms; late also + twice gazed's longest set() " + std::to_string(set_ms) + " ms)");
	if (self.find(std::to_string(p.count) + " pulses") == std::string::npos)
		fail("gazed's own count differs: '" + self + "' vs " + std::to_string(p.count) + " seen");
	if (p.count > 0 && !self_complete)
		fail("gazed's summary has no mean width or set() time: '" + self + "'");
	if (p.count > 0 && self_complete) {
		const double allowed = own_ms + p.worst_gap_ms * 2.0 + set_ms;
		if (std::abs(own - p.mean_ms) > allowed)
			fail("gazed measured " + std::to_string(own) + " ms, the line showed " +
			     std::to_string(p.mean_ms) + " ms; allowed " + std::to_string(allowed) +
			     " ms (" + std::to_string(own_ms) + " + twice the edges' sampling uncertainty " +
			     std::to_string(p.worst_gap_ms) + " + gazed's longest set() " +
			     std::to_string(set_ms) + ")");
	}
	return p;
}

std::string own_summary(const std::string &log)
{
	const std::string self = log_line_with(log, " pulses (width");
	const std::size_t at = self.find("gpio: ");
	return at == std::string::npos ? self : self.substr(at + 6);
}

int check_pulse(const std::string &gazed, const std::string &replay)
{
	SimChip sim;
	if (!sim.create())
		return 1;
	const std::string dir = temp_dir();
	const std::string config = dir + "/gazed.toml";
	write_text(config, "[camera]\nsource = \"replay:" + replay + "\"\n" + kQuick +
			   "[gpio]\npulse_line = \"gpiod:" + sim.chip + ":0\"\npulse_active = \"high\"\n"
			   "pulse_width_ms = " + std::to_string(int(kPulseWidthMs)) + "\n"
			   "pulse_min_interval_ms = 0\npulse_field = \"face\"\n"
			   "level_line = \"gpiod:gazed_level\"\nlevel_field = \"face\"\n");
	const int value_fd = open(sim.value_path(0).c_str(), O_RDONLY);
	const int level_fd = open(sim.value_path(1).c_str(), O_RDONLY);
	if (value_fd < 0 || level_fd < 0) {
		fail("cannot open " + sim.value_path(0) + ": " + std::strerror(errno));
		return 1;
	}
	if (sample(value_fd) != '0')
		fail("line 0 is not 0 before gazed runs");
	Gazed run;
	if (!run.start(gazed, { "--config", config, "--frames", "20", "--results", dir + "/results.jsonl",
				"--log-level", "debug" },
		       dir + "/log"))
		return 1;
	const Sampling s = sample_until_exit(run, value_fd, level_fd, 200, true);
	const std::string log = read_all(dir + "/log");
	if (s.code != 0) {
		fail("gazed exited " + std::to_string(s.code));
		run.tail();
	}
	const Pulses p = measure_pulses(s.edges, kPulseWidthMs, kToleranceMs, kToleranceMs, log, 2.0);
	if (p.count == 0)
		fail("no pulse seen on line 0 (face in the replay: " +
		     log_line_with(log, "summary:") + ")");
	if (!s.level_seen_high)
		fail("level line 1 never went high while gazed saw a face");
	if (sample(level_fd) != '0')
		fail("level line 1 not back to 0 after gazed exited");
	if (g_failures == 0)
		std::printf("PASS gpio-pulse: %d pulse(s) on %s line 0, widths %s ms measured through sysfs "
			    "(target %.0f +- %.0f; edges sampled within %.3f ms); gazed's own: %s; level "
			    "line followed face and was released\n",
			    p.count, sim.chip.c_str(), p.widths.c_str(), kPulseWidthMs, kToleranceMs,
			    p.worst_gap_ms, own_summary(log).c_str());
	close(value_fd);
	close(level_fd);
	return g_failures ? 1 : 0;
}

// gazed with the caller's config on line 0 ("gazed_pulse"): exactly one
// pulse of width_ms; the edges are kept for the caller.
int check_gesture(const std::string &gazed, const std::string &config, const std::string &out,
		  double width_ms)
{
	SimChip sim;
	if (!sim.create())
		return 1;
	const int value_fd = open(sim.value_path(0).c_str(), O_RDONLY);
	if (value_fd < 0) {
		fail("cannot open " + sim.value_path(0) + ": " + std::strerror(errno));
		return 1;
	}
	if (sample(value_fd) != '0')
		fail("line 0 is not 0 before gazed runs");
	Gazed run;
	const std::int64_t t0 = now_ns();
	if (!run.start(gazed, { "--config", config, "--results", out + "/results.jsonl", "--log-level", "debug" },
		       out + "/gazed.log"))
		return 1;
	// A whole sequence with the eye stage takes minutes under emulation.
	const Sampling s = sample_until_exit(run, value_fd, -1, 540, false);
	const double seconds = double(now_ns() - t0) * 1e-9;
	const std::string log = read_all(out + "/gazed.log");
	if (s.code != 0) {
		fail("gazed exited " + std::to_string(s.code));
		run.tail();
	}
	std::FILE *edges = std::fopen((out + "/edges.txt").c_str(), "w");
	for (const Edge &e : s.edges)
		if (edges)
			std::fprintf(edges, "%lld %c %lld\n", (long long)e.t, e.v, (long long)e.gap);
	if (!edges || std::fclose(edges) != 0)
		fail("cannot write " + out + "/edges.txt");
	// With the eye stage busy on the other CPU the set() calls take longer
	// under TCG: gazed's mean was seen 3.5 ms and 25.9 ms off the line's,
	// against < 2 ms in the pulse mode's 20 frames.
	const Pulses p = measure_pulses(s.edges, width_ms, kToleranceMs, kGestureLateMs, log, kGestureOwnMs);
	if (p.count != 1)
		fail(std::to_string(p.count) + " pulses on line 0, expected exactly 1 (" +
		     log_line_with(log, " gestures (blink ") + ")");
	close(value_fd);
	if (g_failures)
		return 1;
	std::printf("PASS gpio-gesture: 1 pulse on %s line 0 in %.1f s of gazed, width %s ms measured "
		    "through sysfs (target %.0f -%.0f/+%.0f; edges sampled within %.3f ms); gazed's own: %s\n",
		    sim.chip.c_str(), seconds, p.widths.c_str(), width_ms, kToleranceMs, kGestureLateMs, p.worst_gap_ms,
		    own_summary(log).c_str());
	return 0;
}

int check_button(const std::string &gazed, const std::string &replay)
{
	SimChip sim;
	if (!sim.create())
		return 1;
	const std::string dir = temp_dir();
	const std::string config = dir + "/gazed.toml";
	// Chatter of ~1 ms against a 100 ms debounce: a guest that loses time
	// slices (emulation, loaded host) stretches the chatter, so the actual
	// intervals are measured and a stall that voids the check is reported.
	const int debounce_ms = 100;
	write_text(config, "[camera]\nsource = \"replay:" + replay + "\"\nloop = true\nrealtime = true\n" +
			   kQuick +
			   "[gpio]\nbutton_line = \"gpiod:" + sim.chip + ":gazed_button\"\n"
			   "button_debounce_ms = " + std::to_string(debounce_ms) + "\n");
	const std::string pull = sim.pull_path(2);
	write_text(pull, "pull-down");
	Gazed run;
	if (!run.start(gazed, { "--config", config, "--log-level", "debug" }, dir + "/log"))
		return 1;
	// The button is watched once gazed's GPIO is open; frames flow after the model load.
	if (!run.wait_log("gpio: button input", 120)) {
		fail("gazed never reported the button input");
		run.tail();
		return 1;
	}
	const int presses = 3;
	double longest_chatter_ms = 0.0, shortest_hold_ms = 1e9;
	std::int64_t last_write = 0;
	auto drive = [&](const char *level, double then_ms, bool chatter) {
		write_text(pull, level);
		const std::int64_t t = now_ns();
		if (last_write) {
			const double interval = double(t - last_write) * 1e-6;
			if (chatter)
				longest_chatter_ms = std::max(longest_chatter_ms, interval);
			else
				shortest_hold_ms = std::min(shortest_hold_ms, interval);
		}
		last_write = t;
		sleep_ms(then_ms);
	};
	for (int i = 0; i < presses; ++i) {
		// Contact bounce, then held; released with bounce too.
		drive("pull-up", 1, false);
		drive("pull-down", 1, true);
		drive("pull-up", 400, true);
		drive("pull-down", 1, false);
		drive("pull-up", 1, true);
		drive("pull-down", 400, true);
	}
	// A glitch much shorter than the debounce time: no press.
	drive("pull-up", 0, false);
	drive("pull-down", 400, true);
	note("chatter intervals up to " + std::to_string(longest_chatter_ms) + " ms, holds from " +
	     std::to_string(shortest_hold_ms) + " ms (debounce " + std::to_string(debounce_ms) + ")");
	if (longest_chatter_ms >= debounce_ms * 0.8 || shortest_hold_ms <= debounce_ms * 1.2) {
		fail("the guest stalled: chatter of " + std::to_string(longest_chatter_ms) +
		     " ms or a hold of " + std::to_string(shortest_hold_ms) + " ms is too close to the " +
		     std::to_string(debounce_ms) + " ms debounce to check it (host overloaded?)");
	}
	const bool logged = run.wait_log("gpio: button press " + std::to_string(presses), 10);
	kill(run.pid, SIGTERM);
	const int code = run.wait_exit(60);
	const std::string log = read_all(dir + "/log");
	if (code != 0)
		fail("gazed exited " + std::to_string(code) + " on SIGTERM");
	if (!logged)
		fail("no 'gpio: button press " + std::to_string(presses) + "' in the log");
	if (log.find("gpio: button press " + std::to_string(presses + 1)) != std::string::npos)
		fail("more presses counted than made (bounces or the glitch got through)");
	const std::string summary = log_line_with(log, "button " + std::to_string(presses) + " presses");
	if (summary.empty())
		fail("summary does not count " + std::to_string(presses) + " presses: '" +
		     log_line_with(log, "gpio: button") + "'");
	const std::string last = log_line_with(log, "gpio: button press " + std::to_string(presses));
	if (g_failures) {
		run.tail();
		return 1;
	}
	std::printf("PASS gpio-button: %d bouncy presses and a glitch through the sim's pull on %s line 2 "
		    "reached gazed as %d debounced presses (%d ms); log: '%s'; summary: '%s'\n",
		    presses, sim.chip.c_str(), presses, debounce_ms,
		    last.substr(last.find("gpio: ")).c_str(), summary.substr(summary.find("gpio: ")).c_str());
	return 0;
}

int check_held(const std::string &gazed, const std::string &replay)
{
	SimChip sim;
	if (!sim.create())
		return 1;
	const std::string dir = temp_dir();
	gpiod_chip *chip = gpiod_chip_open_by_name(sim.chip.c_str());
	gpiod_line *line = chip ? gpiod_chip_get_line(chip, 0) : nullptr;
	if (!line || gpiod_line_request_output(line, "lab-holder", 0) != 0) {
		fail("cannot hold " + sim.chip + " line 0 here: " + std::strerror(errno));
		return 1;
	}
	struct Case {
		const char *what;
		std::string spec;
		std::vector<std::string> expect;
	};
	const std::vector<Case> cases = {
		{ "held line by offset", "gpiod:" + sim.chip + ":0",
		  { "gpio.pulse_line", sim.chip + ":0 (\"gazed_pulse\")", "already in use by \"lab-holder\"" } },
		{ "held line by name", "gpiod:gazed_pulse",
		  { "gpio.pulse_line", sim.chip + ":0", "already in use by \"lab-holder\"" } },
		{ "missing chip", "gpiod:gpiochip77:0", { "gpiochip77", "no such chip" } },
		{ "bad offset", "gpiod:" + sim.chip + ":42", { sim.chip, "has 8 lines", "no line 42" } },
		{ "unknown line name", "gpiod:" + sim.chip + ":nose", { "no line named 'nose'" } },
	};
	std::string seen;
	for (std::size_t i = 0; i < cases.size(); ++i) {
		const Case &c = cases[i];
		const std::string config = dir + "/gazed" + std::to_string(i) + ".toml";
		write_text(config, "[camera]\nsource = \"replay:" + replay + "\"\n" + kQuick +
				   "[gpio]\npulse_line = \"" + c.spec + "\"\n");
		Gazed run;
		const std::int64_t t0 = now_ns();
		run.start(gazed, { "--config", config, "--frames", "5" }, dir + "/log" + std::to_string(i));
		const int code = run.wait_exit(120);
		const double seconds = double(now_ns() - t0) * 1e-9;
		const std::string error = log_line_with(read_all(run.log), "error:");
		if (code != 6) {
			fail(std::string(c.what) + ": gazed exited " + std::to_string(code) + ", expected 6");
			run.tail();
			continue;
		}
		for (const std::string &text : c.expect)
			if (error.find(text) == std::string::npos)
				fail(std::string(c.what) + ": error '" + error + "' does not say '" + text + "'");
		note(std::string(c.what) + ": exit 6 after " + std::to_string(seconds) + " s: " + error);
		if (i == 0)
			seen = error;
	}
	// Still held by us, untouched by gazed's attempts.
	if (read_text(sim.value_path(0)) != "0")
		fail("the held line changed");
	gpiod_line_release(line);
	gpiod_chip_close(chip);
	if (g_failures)
		return 1;
	std::printf("PASS gpio-held: a line held by another consumer, a missing chip, a bad offset and "
		    "an unknown line name each make gazed exit 6 with an error naming them (e.g. '%s')\n",
		    seen.substr(seen.find("error:")).c_str());
	(void)replay;
	return 0;
}

} // namespace

int main(int argc, char **argv)
{
	const std::string mode = argc > 1 ? argv[1] : "";
	if (mode == "gesture" ? argc != 6 : argc != 4) {
		std::fprintf(stderr, "usage: %s pulse|button|held GAZED REPLAY\n"
			     "       %s gesture GAZED CONFIG OUT_DIR WIDTH_MS\n", argv[0], argv[0]);
		return 2;
	}
	g_mode = argv[1];
	signal(SIGPIPE, SIG_IGN);
	if (mode == "gesture")
		return check_gesture(argv[2], argv[3], argv[4], std::atof(argv[5]));
	if (mode == "pulse")
		return check_pulse(argv[2], argv[3]);
	if (mode == "button")
		return check_button(argv[2], argv[3]);
	if (mode == "held")
		return check_held(argv[2], argv[3]);
	std::fprintf(stderr, "unknown mode %s\n", argv[1]);
	return 2;
}
