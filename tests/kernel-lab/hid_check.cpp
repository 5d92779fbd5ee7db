// Inside the kernel lab: gazed's HID backends against the kernel's real
// drivers, read back from the host side through hidapi (hidraw).
//   gazed-hid-check gadget SCRIPT   config/gazed-usb-gadget.sh bound to dummy_udc.0;
//                                   hidg backend -> f_hid -> dummy_hcd -> usbhid -> hidraw;
//                                   then unbind/rebind the UDC while writing
//   gazed-hid-check uhid            uhid backend -> HID core -> hidraw; and the hidapi
//                                   backend against a bridge emulated with uhid
//   gazed-hid-check read KIND FILE  log every report of the joystick/pointer hidraw
//                                   node to FILE until SIGTERM (for gazed end to end),
//                                   one "SECONDS HEX" line each, CLOCK_MONOTONIC
// Each check prints "ok: ..." lines, "FAIL ..." on a failure and "PASS ..." at
// the end; exit 0 only when everything held.
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <fcntl.h>
#include <fstream>
#include <linux/hidraw.h>
#include <linux/input-event-codes.h>
#include <linux/uhid.h>
#include <poll.h>
#include <sstream>
#include <string>
#include <sys/ioctl.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <hidapi/hidapi.h>

#include "hal/hid.h"
#include "hal/hid_reports.h"
#include "hal/hidg/hidg_device.h"
#include "hal/uhid/uhid_device.h"

using namespace gazed::hal;
using Bytes = std::vector<std::uint8_t>;

namespace {

int g_failures = 0;

void ok(const std::string &what) { std::printf("  ok: %s\n", what.c_str()); }
void fail(const std::string &what)
{
	std::printf("FAIL hid: %s\n", what.c_str());
	++g_failures;
}
bool check(bool condition, const std::string &what)
{
	if (condition)
		ok(what);
	else
		fail(what);
	return condition;
}

double now_s()
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

std::string read_text(const std::string &path)
{
	std::ifstream file(path);
	std::ostringstream text;
	text << file.rdbuf();
	return text.str();
}

std::string first_line(const std::string &text) { return text.substr(0, text.find('\n')); }

bool write_text(const std::string &path, const std::string &text)
{
	const int fd = ::open(path.c_str(), O_WRONLY);
	if (fd < 0)
		return false;
	const bool done = ::write(fd, text.data(), text.size()) == ssize_t(text.size());
	::close(fd);
	return done;
}

std::vector<std::string> list_dir(const std::string &path)
{
	std::vector<std::string> names;
	if (DIR *dir = opendir(path.c_str())) {
		while (dirent *entry = readdir(dir))
			if (entry->d_name[0] != '.')
				names.push_back(entry->d_name);
		closedir(dir);
	}
	std::sort(names.begin(), names.end());
	return names;
}

Bytes to_bytes(std::span<const std::uint8_t> span) { return Bytes(span.begin(), span.end()); }

std::string hex(const Bytes &bytes) { return hex_bytes(bytes); }

// The report descriptor the kernel holds for a hidraw node.
Bytes hidraw_descriptor(const std::string &node)
{
	const int fd = ::open(("/dev/" + node).c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return {};
	int size = 0;
	hidraw_report_descriptor descriptor{};
	Bytes out;
	if (ioctl(fd, HIDIOCGRDESCSIZE, &size) == 0 && size > 0) {
		descriptor.size = std::uint32_t(size);
		if (ioctl(fd, HIDIOCGRDESC, &descriptor) == 0)
			out.assign(descriptor.value, descriptor.value + size);
	}
	::close(fd);
	return out;
}

// The hidraw node (e.g. "hidraw1") whose descriptor is this one, waiting up
// to timeout_s for it to appear.
std::string wait_hidraw(std::span<const std::uint8_t> descriptor, double timeout_s)
{
	const Bytes wanted = to_bytes(descriptor);
	const double end = now_s() + timeout_s;
	do {
		for (const std::string &node : list_dir("/sys/class/hidraw"))
			if (hidraw_descriptor(node) == wanted)
				return node;
		sleep_ms(50);
	} while (now_s() < end);
	return "";
}

bool wait_gone(const std::string &node, double timeout_s)
{
	const double end = now_s() + timeout_s;
	while (now_s() < end) {
		if (access(("/sys/class/hidraw/" + node).c_str(), F_OK) != 0)
			return true;
		sleep_ms(50);
	}
	return false;
}

// Bit n of a /sys/class/input/inputN/capabilities/ bitmap (hex words, most
// significant first, each an unsigned long).
bool capability_bit(const std::string &bitmap, unsigned bit)
{
	std::istringstream words(bitmap);
	std::vector<unsigned long long> values;
	std::string word;
	while (words >> word)
		values.push_back(std::strtoull(word.c_str(), nullptr, 16));
	std::reverse(values.begin(), values.end());
	const unsigned bits = 8 * sizeof(long);
	const std::size_t index = bit / bits;
	return index < values.size() && ((values[index] >> (bit % bits)) & 1);
}

// The kernel's HID parser made an input device of the node with these
// capabilities.
void check_input_capabilities(const std::string &node, const std::string &what,
			      const std::vector<unsigned> &abs, const std::vector<unsigned> &keys)
{
	const std::string input_dir = "/sys/class/hidraw/" + node + "/device/input";
	const std::vector<std::string> inputs = list_dir(input_dir);
	if (inputs.empty()) {
		fail(what + ": " + node + " has no input device: hid-input did not accept the descriptor");
		return;
	}
	const std::string caps = input_dir + "/" + inputs[0] + "/capabilities/";
	const std::string abs_bits = read_text(caps + "abs");
	const std::string key_bits = read_text(caps + "key");
	bool all = true;
	for (unsigned code : abs)
		all = all && capability_bit(abs_bits, code);
	for (unsigned code : keys)
		all = all && capability_bit(key_bits, code);
	check(all, what + ": " + node + " -> " + inputs[0] + " (\"" +
			   first_line(read_text(input_dir + "/" + inputs[0] + "/name")) +
			   "\") has every expected ABS_ and BTN_ bit (abs " + abs_bits.substr(0, abs_bits.find('\n')) +
			   ", key " + key_bits.substr(0, key_bits.find('\n')) + ")");
}

const std::vector<unsigned> kJoystickAbs = { ABS_X, ABS_Y, ABS_RX, ABS_RY };
const std::vector<unsigned> kJoystickKeys = { BTN_TRIGGER, BTN_THUMB, BTN_THUMB2, BTN_TOP,
					      BTN_TOP2, BTN_PINKIE, BTN_BASE, BTN_BASE2 };
const std::vector<unsigned> kPointerAbs = { ABS_X, ABS_Y };
const std::vector<unsigned> kPointerKeys = { BTN_LEFT, BTN_RIGHT, BTN_MIDDLE };

Bytes joystick_report(int i)
{
	JoystickState state;
	state.axes = { std::int16_t(-32767 + 1291 * i), std::int16_t(32767 - 977 * i),
		       std::int16_t(i * 37 - 1000), std::int16_t(i & 1 ? -i : i * 300) };
	state.buttons = std::uint8_t(0x5a ^ i);
	std::array<std::uint8_t, kJoystickReportSize> out{};
	pack_joystick_report(state, out);
	return to_bytes(out);
}

Bytes pointer_report(int i)
{
	PointerState state;
	state.x = std::uint16_t((i * 1499) & 0x7fff);
	state.y = std::uint16_t(32767 - i * 311);
	state.buttons = std::uint8_t(i % 8);
	std::array<std::uint8_t, kPointerReportSize> out{};
	pack_pointer_report(state, out);
	return to_bytes(out);
}

// Writes count reports through device and reads each back through hidapi;
// returns how many came back byte for byte. A report the gadget drops
// because the host has not fetched the previous one yet is written again.
int write_and_read_back(HidDevice &device, hid_device *host, int count, Bytes (*make)(int),
			int first, std::string &mismatch)
{
	int matched = 0;
	for (int i = first; i < first + count; ++i) {
		const Bytes report = make(i);
		HidWriteStatus status = HidWriteStatus::Dropped;
		for (int attempt = 0; attempt < 200; ++attempt) {
			status = device.write(report);
			if (status != HidWriteStatus::Dropped)
				break;
			sleep_ms(5);
		}
		if (status != HidWriteStatus::Sent) {
			mismatch = "report " + std::to_string(i) + " not sent: " + device.last_error();
			return matched;
		}
		std::uint8_t buffer[64];
		const int got = hid_read_timeout(host, buffer, sizeof(buffer), 2000);
		const Bytes back(buffer, buffer + std::max(got, 0));
		if (back != report) {
			mismatch = "report " + std::to_string(i) + ": wrote " + hex(report) + ", read " +
				   (got < 0 ? "error" : got == 0 ? "nothing in 2 s" : hex(back));
			return matched;
		}
		++matched;
	}
	return matched;
}

hid_device *open_host(const std::string &node)
{
	return hid_open_path(("/dev/" + node).c_str());
}

int gadget_check(const std::string &script)
{
	const std::string gadget = "/sys/kernel/config/usb_gadget/gazed";
	const double t0 = now_s();
	std::string command = "sh " + script + " start dummy_udc.0";
	if (!check(std::system(command.c_str()) == 0, command))
		return 1;
	// Idempotent: a second start leaves it bound as it is.
	const std::string dev_before = read_text(gadget + "/functions/hid.joystick/dev");
	check(std::system(command.c_str()) == 0 &&
		      read_text(gadget + "/functions/hid.joystick/dev") == dev_before &&
		      read_text(gadget + "/UDC") == "dummy_udc.0\n",
	      "second start is a no-op (still bound to dummy_udc.0, same hidg node)");

	const auto joystick_descriptor = hid_report_descriptor(HidReportKind::Joystick);
	const auto pointer_descriptor = hid_report_descriptor(HidReportKind::Pointer);
	const std::string joystick_node = wait_hidraw(joystick_descriptor, 20);
	const std::string pointer_node = wait_hidraw(pointer_descriptor, 5);
	if (!check(!joystick_node.empty() && !pointer_node.empty(),
		   "host side enumerated the gadget: HIDIOCGRDESC of " + joystick_node + " and " +
			   pointer_node + " equals gazed's joystick and pointer descriptors (" +
			   std::to_string(now_s() - t0).substr(0, 4) + " s after start)"))
		return 1;
	const std::string uevent = read_text("/sys/class/hidraw/" + joystick_node + "/device/uevent");
	check(uevent.find("HID_ID=0003:00001D6B:00000104") != std::string::npos,
	      joystick_node + " is a USB HID device 1d6b:0104 (" +
		      uevent.substr(uevent.find("HID_ID="), 29) + ")");
	check_input_capabilities(joystick_node, "joystick", kJoystickAbs, kJoystickKeys);
	check_input_capabilities(pointer_node, "pointer", kPointerAbs, kPointerKeys);

	std::string error;
	std::unique_ptr<HidDevice> joystick = create_hid_device("hidg:hid.joystick", error);
	std::unique_ptr<HidDevice> pointer = create_hid_device("hidg:hid.pointer", error);
	HidOpenOptions options;
	options.max_report_size = kJoystickReportSize;
	bool opened = joystick && joystick->open(joystick_descriptor, options);
	if (!check(opened, "hidg backend opened hid.joystick: " +
				   (joystick ? joystick->describe() + " " + joystick->last_error() : error)))
		return 1;
	check(static_cast<HidgDevice &>(*joystick).descriptor_verified(),
	      "hidg backend compared the gadget's configfs report_desc with gazed's");
	options.max_report_size = kPointerReportSize;
	opened = pointer && pointer->open(pointer_descriptor, options);
	if (!check(opened, "hidg backend opened hid.pointer: " +
				   (pointer ? pointer->describe() + " " + pointer->last_error() : error)))
		return 1;
	// A descriptor that differs from the gadget's is refused.
	{
		HidgDevice wrong("hid.joystick");
		const bool refused = !wrong.open(pointer_descriptor, options);
		check(refused && wrong.last_error().find("different report descriptor") != std::string::npos,
		      "hidg backend refuses to write pointer reports to the joystick function: " +
			      wrong.last_error().substr(0, 90) + "...");
	}

	hid_device *host_joystick = open_host(joystick_node);
	hid_device *host_pointer = open_host(pointer_node);
	if (!check(host_joystick && host_pointer, "hidapi opened " + joystick_node + " and " + pointer_node))
		return 1;
	std::string mismatch;
	double t = now_s();
	int n = write_and_read_back(*joystick, host_joystick, 100, joystick_report, 0, mismatch);
	check(n == 100, "100 joystick reports written to hidg read back from " + joystick_node +
				" byte for byte (" + std::to_string(n) + " matched, " +
				std::to_string(int((now_s() - t) * 1000)) + " ms) " + mismatch);
	t = now_s();
	n = write_and_read_back(*pointer, host_pointer, 100, pointer_report, 0, mismatch);
	check(n == 100, "100 pointer reports read back from " + pointer_node + " byte for byte (" +
				std::to_string(n) + " matched, " +
				std::to_string(int((now_s() - t) * 1000)) + " ms) " + mismatch);

	// Fault: the gadget leaves its UDC (cable out) while reports are written.
	const std::uint64_t sent_before = joystick->sent_reports();
	const std::uint64_t dropped_before = joystick->dropped_reports();
	check(write_text(gadget + "/UDC", "\n"), "unbound the gadget from dummy_udc.0");
	check(wait_gone(joystick_node, 10), joystick_node + " went away on the host side");
	hid_close(host_joystick);
	hid_close(host_pointer);
	int dropped = 0, others = 0;
	t = now_s();
	for (int i = 0; i < 50; ++i) {
		const HidWriteStatus status = joystick->write(joystick_report(i));
		(status == HidWriteStatus::Dropped ? dropped : others)++;
	}
	const double drop_ms = (now_s() - t) * 1000;
	check(dropped == 50 && joystick->dropped_reports() - dropped_before == 50 &&
		      joystick->sent_reports() == sent_before,
	      "unbound: 50 writes returned Dropped at once (" + std::to_string(drop_ms).substr(0, 5) +
		      " ms for all), dropped count +" +
		      std::to_string(joystick->dropped_reports() - dropped_before) + ", sent unchanged; " +
		      joystick->last_error());
	check(joystick->last_error().find(std::strerror(ESHUTDOWN)) != std::string::npos,
	      "the reason is ESHUTDOWN");

	check(write_text(gadget + "/UDC", "dummy_udc.0"), "bound the gadget to dummy_udc.0 again");
	const std::string joystick_again = wait_hidraw(joystick_descriptor, 20);
	const std::string pointer_again = wait_hidraw(pointer_descriptor, 5);
	if (!check(!joystick_again.empty(), "host enumerated it again: " + joystick_again))
		return 1;
	host_joystick = open_host(joystick_again);
	host_pointer = open_host(pointer_again);
	// The same open fd writes again once the host has configured the gadget.
	const std::uint64_t dropped_while_configuring = joystick->dropped_reports();
	n = write_and_read_back(*joystick, host_joystick, 20, joystick_report, 200, mismatch);
	check(n == 20, "after rebinding, the same hidg fd's reports read back again, 20 of 20 byte "
		       "for byte (" + std::to_string(joystick->dropped_reports() - dropped_while_configuring) +
			       " more dropped while the host configured it) " + mismatch);
	n = write_and_read_back(*pointer, host_pointer, 20, pointer_report, 200, mismatch);
	check(n == 20, "pointer reports resume too: 20 of 20 " + mismatch);
	std::printf("  counts: joystick %llu sent, %llu dropped; pointer %llu sent, %llu dropped\n",
		    (unsigned long long)joystick->sent_reports(),
		    (unsigned long long)joystick->dropped_reports(),
		    (unsigned long long)pointer->sent_reports(),
		    (unsigned long long)pointer->dropped_reports());
	if (host_joystick)
		hid_close(host_joystick);
	if (host_pointer)
		hid_close(host_pointer);
	joystick->close();
	pointer->close();

	command = "sh " + script + " stop";
	check(std::system(command.c_str()) == 0 && access(gadget.c_str(), F_OK) != 0,
	      command + ": the gadget is gone");
	return 0;
}

// A HID bridge emulated with raw uhid: presents the bridge descriptor and
// collects what gazed's hidapi backend writes to it.
class FakeBridge {
public:
	bool create()
	{
		fd_ = ::open("/dev/uhid", O_RDWR | O_CLOEXEC);
		if (fd_ < 0)
			return false;
		uhid_event event{};
		event.type = UHID_CREATE2;
		std::strcpy(reinterpret_cast<char *>(event.u.create2.name), "gazed test bridge");
		const auto descriptor = hid_bridge_descriptor();
		event.u.create2.rd_size = std::uint16_t(descriptor.size());
		event.u.create2.bus = 0x03;
		event.u.create2.vendor = 0xcafe;
		event.u.create2.product = 0x4001;
		std::memcpy(event.u.create2.rd_data, descriptor.data(), descriptor.size());
		return ::write(fd_, &event, sizeof(event)) == ssize_t(sizeof(event));
	}
	void destroy()
	{
		if (fd_ < 0)
			return;
		uhid_event event{};
		event.type = UHID_DESTROY;
		(void)!::write(fd_, &event, sizeof(event));
		::close(fd_);
		fd_ = -1;
	}
	// The next UHID_OUTPUT's data (65 bytes: hidraw's 0 report ID, then the message).
	Bytes next_output(int timeout_ms)
	{
		const double end = now_s() + timeout_ms / 1000.0;
		while (now_s() < end) {
			pollfd p{ fd_, POLLIN, 0 };
			if (poll(&p, 1, 50) <= 0)
				continue;
			uhid_event event{};
			if (::read(fd_, &event, sizeof(event)) <= 0)
				continue;
			if (event.type == UHID_OUTPUT)
				return Bytes(event.u.output.data, event.u.output.data + event.u.output.size);
		}
		return {};
	}
	~FakeBridge() { destroy(); }

private:
	int fd_ = -1;
};

void bridge_check()
{
	FakeBridge bridge;
	if (!check(bridge.create(), "emulated HID bridge cafe:4001 created with uhid"))
		return;
	const std::string node = wait_hidraw(hid_bridge_descriptor(), 10);
	if (!check(!node.empty(), "bridge appeared as " + node))
		return;
	std::string error;
	std::unique_ptr<HidDevice> device = create_hid_device("hidapi:/dev/" + node, error);
	HidOpenOptions options;
	options.max_report_size = kJoystickReportSize;
	const auto descriptor = hid_report_descriptor(HidReportKind::Joystick);
	const bool opened = device && device->open(descriptor, options);
	if (!check(opened, "hidapi backend opened " + node + (device ? " " + device->last_error() : error)))
		return;
	std::array<std::uint8_t, kBridgeMessageSize> expected{};
	pack_bridge_hello(descriptor, expected);
	Bytes wanted(1, 0);
	wanted.insert(wanted.end(), expected.begin(), expected.end());
	Bytes got = bridge.next_output(3000);
	check(got == wanted, "the bridge received the hello: " + hex(Bytes(got.begin(), got.begin() + std::min<std::size_t>(got.size(), 10))) + " ...");
	int matched = 0;
	for (int i = 0; i < 30; ++i) {
		const Bytes report = joystick_report(i);
		if (device->write(report) != HidWriteStatus::Sent)
			break;
		pack_bridge_report(report, expected);
		wanted.assign(1, 0);
		wanted.insert(wanted.end(), expected.begin(), expected.end());
		if (bridge.next_output(3000) != wanted)
			break;
		++matched;
	}
	for (int i = 0; i < 100 && device->sent_reports() < 30; ++i)
		sleep_ms(10);
	check(matched == 30 && device->sent_reports() == 30,
	      "30 joystick reports reached the bridge as documented 64-byte messages through "
	      "hidraw, byte for byte (" + std::to_string(matched) + " matched, " +
		      std::to_string(device->sent_reports()) + " sent)");
	// The bridge unplugged: reports are dropped, not waited for.
	bridge.destroy();
	wait_gone(node, 5);
	int dropped = 0;
	for (int i = 0; i < 20; ++i) {
		if (device->write(joystick_report(i)) == HidWriteStatus::Dropped)
			++dropped;
		sleep_ms(20);
	}
	check(dropped >= 19 && device->dropped_reports() >= 19,
	      "bridge gone: " + std::to_string(dropped) + " of 20 writes returned Dropped, " +
		      std::to_string(device->dropped_reports()) + " counted; " + device->last_error());
	device->close();
}

int uhid_check()
{
	const auto descriptor = hid_report_descriptor(HidReportKind::Joystick);
	std::string error;
	std::unique_ptr<HidDevice> device = create_hid_device("uhid:gazed lab joystick", error);
	HidOpenOptions options;
	options.max_report_size = kJoystickReportSize;
	const double t0 = now_s();
	const bool opened = device && device->open(descriptor, options);
	if (!check(opened, "uhid backend created a joystick: " +
				   (device ? device->describe() + " " + device->last_error() : error)))
		return 1;
	const std::string node = wait_hidraw(descriptor, 10);
	if (!check(!node.empty(), "it appeared as " + node + " with HIDIOCGRDESC equal to gazed's "
				  "joystick descriptor (" + std::to_string(now_s() - t0).substr(0, 4) + " s)"))
		return 1;
	const std::string uevent = read_text("/sys/class/hidraw/" + node + "/device/uevent");
	check(uevent.find("HID_NAME=gazed lab joystick") != std::string::npos,
	      "the host sees the name \"gazed lab joystick\"");
	check_input_capabilities(node, "uhid joystick", kJoystickAbs, kJoystickKeys);
	hid_device *host = open_host(node);
	if (!check(host != nullptr, "hidapi opened " + node))
		return 1;
	std::string mismatch;
	const int n = write_and_read_back(*device, host, 100, joystick_report, 0, mismatch);
	check(n == 100, "100 reports written to uhid read back from " + node + " byte for byte " + mismatch);
	check(static_cast<UhidDevice &>(*device).started() && static_cast<UhidDevice &>(*device).opened(),
	      "uhid reported UHID_START and UHID_OPEN (the reader)");
	hid_close(host);
	device->close();
	check(wait_gone(node, 5), "UHID_DESTROY removed " + node);

	std::unique_ptr<HidDevice> pointer = create_hid_device("uhid", error);
	options.max_report_size = kPointerReportSize;
	if (check(pointer && pointer->open(hid_report_descriptor(HidReportKind::Pointer), options),
		  "uhid backend created a pointer")) {
		const std::string pnode = wait_hidraw(hid_report_descriptor(HidReportKind::Pointer), 10);
		check_input_capabilities(pnode, "uhid pointer", kPointerAbs, kPointerKeys);
		if (hid_device *phost = open_host(pnode)) {
			const int m = write_and_read_back(*pointer, phost, 50, pointer_report, 0, mismatch);
			check(m == 50, "50 pointer reports read back byte for byte " + mismatch);
			hid_close(phost);
		}
		pointer->close();
	}
	bridge_check();
	return 0;
}

volatile sig_atomic_t g_stop = 0;
void on_term(int) { g_stop = 1; }

// Reads every report of the hidraw node with this descriptor into out, one
// line "SECONDS HEX" each, until SIGTERM; follows the node when it goes away
// and comes back (the gadget unbound and bound again). SECONDS is when the
// read returned, CLOCK_MONOTONIC (steady_clock), the clock of gazed's logged
// arrival_ns / processed_ns / written_ns, so a report lines up with a frame.
int read_reports(const std::string &kind_name, const std::string &out_path)
{
	HidReportKind kind;
	if (!parse_hid_report_kind(kind_name, kind)) {
		std::printf("FAIL hid: read: unknown report kind %s\n", kind_name.c_str());
		return 2;
	}
	std::signal(SIGTERM, on_term);
	std::FILE *out = std::fopen(out_path.c_str(), "w");
	if (!out)
		return 1;
	int reports = 0, opens = 0;
	while (!g_stop) {
		const std::string node = wait_hidraw(hid_report_descriptor(kind), 0.2);
		if (node.empty())
			continue;
		hid_device *host = open_host(node);
		if (!host) {
			sleep_ms(50);
			continue;
		}
		++opens;
		std::fprintf(out, "%.6f open %s\n", now_s(), node.c_str());
		std::fflush(out);
		while (!g_stop) {
			std::uint8_t buffer[64];
			const int got = hid_read_timeout(host, buffer, sizeof(buffer), 100);
			if (got < 0)
				break;
			if (got == 0)
				continue;
			std::fprintf(out, "%.6f %s\n", now_s(), hex(Bytes(buffer, buffer + got)).c_str());
			std::fflush(out);
			++reports;
		}
		hid_close(host);
		std::fprintf(out, "%.6f closed %s\n", now_s(), node.c_str());
		std::fflush(out);
	}
	std::fclose(out);
	std::fprintf(stderr, "hid read %s: %d reports, %d opens\n", kind_name.c_str(), reports, opens);
	return 0;
}

} // namespace

int main(int argc, char **argv)
{
	const std::string mode = argc > 1 ? argv[1] : "";
	if (hid_init() != 0) {
		std::printf("FAIL hid: hid_init failed\n");
		return 1;
	}
	const double t0 = now_s();
	if (mode == "gadget" && argc > 2)
		gadget_check(argv[2]);
	else if (mode == "uhid")
		uhid_check();
	else if (mode == "read" && argc > 3)
		return read_reports(argv[2], argv[3]);
	else {
		std::printf("FAIL hid: usage: %s gadget SCRIPT | uhid\n", argv[0]);
		return 2;
	}
	hid_exit();
	if (g_failures) {
		std::printf("FAIL hid %s: %d checks failed (%.1f s)\n", mode.c_str(), g_failures, now_s() - t0);
		return 1;
	}
	std::printf("PASS hid %s (%.1f s)\n", mode.c_str(), now_s() - t0);
	return 0;
}
