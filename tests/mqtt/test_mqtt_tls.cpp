// MqttPublisher against a real mosquitto that takes TLS only, with a client
// certificate and a password (a CA, the broker's and the client's
// certificates made with the openssl command for each test): events arrive
// over it byte for byte; a wrong password, a broker certificate the CA file
// does not vouch for and a missing client certificate are refused, said in
// one warning that names the reason, and lose nothing: the events wait, and
// arrive once the cause is fixed.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/log.h"
#include "daemon/mqtt_publisher.h"
#include "tests/support/mosquitto_broker.h"
#include "tests/support/mqtt_subscriber.h"
#include "tests/support/run_command.h"

namespace gazed {
namespace {

using namespace std::chrono_literals;

// stderr (where gazed logs) into a file while it lives.
class StderrCapture {
public:
	explicit StderrCapture(const std::string &path) : path_(path)
	{
		std::fflush(stderr);
		saved_ = ::dup(2);
		const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
		::dup2(fd, 2);
		::close(fd);
	}
	~StderrCapture()
	{
		std::fflush(stderr);
		::dup2(saved_, 2);
		::close(saved_);
	}
	std::string text() const
	{
		std::fflush(stderr);
		return test::read_file(path_);
	}

private:
	std::string path_;
	int saved_ = -1;
};

int count_lines_with(const std::string &text, const std::string &a, const std::string &b)
{
	int n = 0;
	std::size_t start = 0;
	while (start < text.size()) {
		std::size_t end = text.find('\n', start);
		if (end == std::string::npos)
			end = text.size();
		const std::string line = text.substr(start, end - start);
		n += line.find(a) != std::string::npos && line.find(b) != std::string::npos;
		start = end + 1;
	}
	return n;
}

// Each mqtt warning's reason: the line up to "; retrying" (the rest counts
// the buffered events).
std::vector<std::string> warned_reasons(const std::string &text)
{
	std::vector<std::string> reasons;
	std::size_t start = 0;
	while ((start = text.find("warning: mqtt:", start)) != std::string::npos) {
		const std::size_t end = std::min(text.find("; retrying", start), text.find('\n', start));
		reasons.push_back(text.substr(start, end - start));
		start = end;
	}
	return reasons;
}

// The certificate's notAfter as openssl reads it, seconds since 1970 UTC.
std::int64_t openssl_end(const std::string &path)
{
	const test::CommandResult r =
		test::run_command("openssl x509 -in " + path + " -noout -enddate -dateopt iso_8601");
	std::tm tm{};
	const std::size_t eq = r.out.find('=');
	if (eq == std::string::npos || !strptime(r.out.c_str() + eq + 1, "%Y-%m-%d %H:%M:%S", &tm))
		return -1;
	return static_cast<std::int64_t>(timegm(&tm));
}

std::string event(int seq)
{
	char payload[96];
	std::snprintf(payload, sizeof(payload), "{\"seq\":%d,\"type\":\"attention_end\",\"dwell_ms\":%d}",
		      seq, seq * 100);
	return payload;
}

class MqttTlsTest : public ::testing::Test {
protected:
	void SetUp() override
	{
		if (test::MosquittoBroker::binary().empty())
			GTEST_SKIP() << "mosquitto is not installed (apt-get install mosquitto)";
		if (test::run_command("(command -v openssl && command -v mosquitto_passwd)").exit_code != 0)
			GTEST_SKIP() << "openssl or mosquitto_passwd is not installed "
					"(apt-get install openssl mosquitto)";
		daemon::set_log_level(getenv("GAZED_TEST_DEBUG") ? daemon::LogLevel::Debug
								 : daemon::LogLevel::Warning);
		dir_ = test::make_temp_dir();
		// EC keys: quick to make. The broker's certificate names the
		// address the publisher connects to, as TLS checks it.
		const std::string make =
			"(set -e; cd " + dir_ +
			"; key='-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes'"
			"; openssl req -x509 $key -keyout ca.key -out ca.pem -days 365 -subj /CN=gazed-test-ca"
			"; openssl req -x509 $key -keyout other-ca.key -out other-ca.pem -days 365"
			" -subj /CN=gazed-other-ca"
			"; openssl req $key -keyout server.key -out server.csr -subj /CN=127.0.0.1"
			"; printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > server.ext"
			"; openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial"
			" -out server.pem -days 365 -extfile server.ext"
			"; openssl req $key -keyout client.key -out client.csr -subj /CN=kiosk-tls"
			"; openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial"
			" -out client.pem -days 365"
			// Ended yesterday (-days -1), signed by the same CA.
			"; openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial"
			" -out client-expired.pem -days -1"
			"; mosquitto_passwd -b -c passwd kiosk right-password"
			"; printf 'right-password\\n' > password; chmod 600 password)";
		const test::CommandResult made = test::run_command(make);
		ASSERT_EQ(made.exit_code, 0) << made.err;
		security_.ca_file = dir_ + "/ca.pem";
		security_.cert_file = dir_ + "/server.pem";
		security_.key_file = dir_ + "/server.key";
		security_.require_certificate = true;
		security_.password_file = dir_ + "/passwd";
		ASSERT_TRUE(broker_.start(dir_, &security_))
			<< "mosquitto did not start; log: " << test::read_file(dir_ + "/mosquitto.log");
	}
	void TearDown() override
	{
		broker_.stop();
		if (!dir_.empty())
			std::system(("rm -rf " + dir_).c_str());
	}

	// The publisher's side: every credential right.
	daemon::MqttConfig config(const std::string &device) const
	{
		daemon::MqttConfig c;
		c.enabled = true;
		c.host = "127.0.0.1";
		c.port = broker_.secure_port();
		c.device_id = device;
		c.keepalive_s = 5;
		c.reconnect_min_s = 0.1;
		c.reconnect_max_s = 0.4;
		c.username = "kiosk";
		c.password_file = dir_ + "/password";
		c.tls_ca_file = dir_ + "/ca.pem";
		c.tls_cert_file = dir_ + "/client.pem";
		c.tls_key_file = dir_ + "/client.key";
		return c;
	}

	// Publishes n events while the broker refuses, checks they wait.
	void publish_while_refused(daemon::MqttPublisher &publisher, int n)
	{
		ASSERT_TRUE(test::wait_until([&] { return publisher.stats().connect_failures >= 3; }, 10s))
			<< "connect failures: " << publisher.stats().connect_failures;
		for (int i = 0; i < n; ++i)
			ASSERT_TRUE(publisher.publish("event/attention", event(i)));
		const daemon::MqttStats stats = publisher.stats();
		EXPECT_FALSE(stats.connected);
		EXPECT_EQ(stats.connects, 0u);
		EXPECT_EQ(stats.buffered, std::size_t(n));
		EXPECT_EQ(stats.dropped, 0u);
	}

	// A publisher with c that cannot connect: it keeps the events, gazed's
	// log warned of reason once and of no reason twice, and its last error
	// is one of the reasons warned of. Returns the last error.
	std::string expect_refused_once(const daemon::MqttConfig &c, const std::string &reason)
	{
		StderrCapture log(dir_ + "/gazed.log");
		daemon::MqttPublisher publisher;
		std::string error;
		EXPECT_TRUE(publisher.start(c, error)) << error;
		publish_while_refused(publisher, 5);
		const std::string why = publisher.stats().last_error;
		const std::string text = log.text();
		EXPECT_EQ(count_lines_with(text, "cannot connect", reason), 1) << text;
		EXPECT_EQ(count_lines_with(text, "warning: mqtt:", " " + why + "; retrying"), 1)
			<< "last error: " << why << "\n" << text;
		const std::vector<std::string> warned = warned_reasons(text);
		for (std::size_t i = 0; i < warned.size(); ++i)
			EXPECT_EQ(std::count(warned.begin(), warned.end(), warned[i]), 1) << text;
		std::printf("gazed's log:\n%s", text.c_str());
		return why;
	}

	std::string dir_;
	test::BrokerSecurity security_;
	test::MosquittoBroker broker_;
};

TEST_F(MqttTlsTest, EventsArriveOverTlsWithACertificateAndAPassword)
{
	test::MqttSubscriber sub(broker_.port(), "test-sub-tls", false);
	ASSERT_TRUE(sub.start());
	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(config("kiosk-tls"), error)) << error;
	ASSERT_TRUE(test::wait_until([&] { return sub.has("gazed/kiosk-tls/status", "\"online\""); }, 10s))
		<< "last error: " << publisher.stats().last_error;
	constexpr int kEvents = 20;
	for (int i = 0; i < kEvents; ++i)
		ASSERT_TRUE(publisher.publish("event/attention", event(i)));
	ASSERT_TRUE(publisher.wait_all_acknowledged(5000));
	ASSERT_TRUE(test::wait_until(
		[&] { return sub.seqs("gazed/kiosk-tls/event/attention").size() >= kEvents; }, 5s));
	std::vector<std::string> payloads;
	for (const test::MqttMessage &m : sub.messages())
		if (m.topic == "gazed/kiosk-tls/event/attention")
			payloads.push_back(m.payload);
	ASSERT_EQ(payloads.size(), std::size_t(kEvents));
	for (int i = 0; i < kEvents; ++i)
		EXPECT_EQ(payloads[i], event(i));
	const daemon::MqttStats stats = publisher.stats();
	EXPECT_EQ(stats.connects, 1u);
	EXPECT_EQ(stats.connect_failures, 0u);
	EXPECT_STREQ(stats.last_error, "");
	EXPECT_EQ(stats.tls_expires, openssl_end(dir_ + "/client.pem"));
	// The broker saw the client as TLS with its certificate, not anonymous.
	const std::string log = test::read_file(dir_ + "/mosquitto.log");
	EXPECT_NE(log.find("u'kiosk'"), std::string::npos) << log;
}

TEST_F(MqttTlsTest, AWrongPasswordIsRefusedSaidOnceAndLosesNothing)
{
	std::ofstream(dir_ + "/password") << "wrong-password\n";
	test::MqttSubscriber sub(broker_.port(), "test-sub-auth", true);
	ASSERT_TRUE(sub.start());
	StderrCapture log(dir_ + "/gazed.log");
	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(config("kiosk-auth"), error)) << error;
	constexpr int kEvents = 10;
	publish_while_refused(publisher, kEvents);
	EXPECT_NE(std::string(publisher.stats().last_error).find("not authorised"), std::string::npos)
		<< publisher.stats().last_error;
	const std::string port = std::to_string(broker_.secure_port());
	EXPECT_EQ(count_lines_with(log.text(), "127.0.0.1:" + port + " refused the connection",
				   "not authorised"),
		  1)
		<< log.text();

	// The broker's operator adds the password the device has; after the
	// broker's restart every event waiting arrives.
	ASSERT_EQ(test::run_command("mosquitto_passwd -b " + dir_ + "/passwd kiosk wrong-password")
			  .exit_code,
		  0);
	broker_.stop();
	ASSERT_TRUE(broker_.start(dir_));
	ASSERT_TRUE(publisher.wait_all_acknowledged(15000))
		<< "buffered " << publisher.stats().buffered << ", last error "
		<< publisher.stats().last_error;
	ASSERT_TRUE(test::wait_until(
		[&] { return sub.seqs("gazed/kiosk-auth/event/attention").size() >= kEvents; }, 10s));
	const std::vector<int> got = sub.seqs("gazed/kiosk-auth/event/attention");
	for (int i = 0; i < kEvents; ++i)
		EXPECT_NE(std::find(got.begin(), got.end(), i), got.end()) << "event " << i << " lost";
	EXPECT_EQ(publisher.stats().dropped, 0u);
	EXPECT_STREQ(publisher.stats().last_error, "");
	EXPECT_EQ(count_lines_with(log.text(), "refused the connection", "not authorised"), 1)
		<< log.text();
	std::printf("gazed's log:\n%s", log.text().c_str());
}

TEST_F(MqttTlsTest, ABrokerCertificateTheCaDoesNotSignIsRefused)
{
	daemon::MqttConfig c = config("kiosk-ca");
	c.tls_ca_file = dir_ + "/other-ca.pem";
	const std::string why = expect_refused_once(c, "certificate verify failed");
	EXPECT_NE(why.find("certificate verify failed"), std::string::npos) << why;
}

TEST_F(MqttTlsTest, NoClientCertificateIsRefused)
{
	daemon::MqttConfig c = config("kiosk-nocert");
	c.tls_cert_file.clear();
	c.tls_key_file.clear();
	// TLS 1.3: the broker's alert comes after the handshake, as the
	// connection's first read; some attempts read a bare "Protocol error"
	// instead, so the last error can be either (each is warned of once).
	expect_refused_once(c, "certificate required");
}

TEST_F(MqttTlsTest, ATruncatedCaFileIsAConfigErrorAtStart)
{
	// Half of the CA's PEM: it has the BEGIN line, but no certificate can be
	// read from it. Said at start, not as OpenSSL's "Unable to load CA
	// certificates" at every connect.
	const std::string pem = test::read_file(dir_ + "/ca.pem");
	std::ofstream(dir_ + "/truncated.pem") << pem.substr(0, pem.size() / 2);
	daemon::MqttConfig c = config("kiosk-truncated");
	c.tls_ca_file = dir_ + "/truncated.pem";
	daemon::MqttPublisher publisher;
	std::string error;
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_EQ(error, "mqtt.tls_ca_file '" + c.tls_ca_file +
				 "': certificate 1: no END line (the file is cut short)");
}

TEST_F(MqttTlsTest, AnExpiredClientCertificateIsSaidAtStartAndLosesNothing)
{
	daemon::MqttConfig c = config("kiosk-expired");
	c.tls_cert_file = dir_ + "/client-expired.pem";
	StderrCapture log(dir_ + "/gazed.log");
	daemon::MqttPublisher publisher;
	std::string error;
	// Not an error: the device's other outputs go on, and the events wait
	// for a renewed certificate.
	ASSERT_TRUE(publisher.start(c, error)) << error;
	EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.tls_cert_file '" + c.tls_cert_file + "': expired on ",
				   "; the connection will be refused until it is renewed"),
		  1)
		<< log.text();
	EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.tls_", ""), 1) << log.text();
	EXPECT_EQ(publisher.stats().tls_expires, openssl_end(c.tls_cert_file));
	publish_while_refused(publisher, 5);
	std::printf("gazed's log:\n%s", log.text().c_str());
}

TEST_F(MqttTlsTest, AnExpiredCertificateRenewedOnDiskIsUsedAtTheNextConnect)
{
	// The certificate a fleet's tooling renews in place while gazed runs:
	// gazed is not restarted, and the events kept meanwhile arrive.
	ASSERT_EQ(test::run_command("cp " + dir_ + "/client-expired.pem " + dir_ + "/client-renewed.pem")
			  .exit_code,
		  0);
	daemon::MqttConfig c = config("kiosk-renewed");
	c.tls_cert_file = dir_ + "/client-renewed.pem";
	test::MqttSubscriber sub(broker_.port(), "test-sub-renewed", true);
	ASSERT_TRUE(sub.start());
	StderrCapture log(dir_ + "/gazed.log");
	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(c, error)) << error;
	constexpr int kEvents = 5;
	publish_while_refused(publisher, kEvents);
	// Refused for the date (TLS 1.3 reads some attempts as a bare protocol
	// error, so last_error may be either; the alert is warned of once).
	EXPECT_EQ(count_lines_with(log.text(), "cannot connect", "certificate expired"), 1) << log.text();

	ASSERT_EQ(test::run_command("cp " + dir_ + "/client.pem " + c.tls_cert_file).exit_code, 0);
	ASSERT_TRUE(publisher.wait_all_acknowledged(15000))
		<< "buffered " << publisher.stats().buffered << ", last error "
		<< publisher.stats().last_error;
	ASSERT_TRUE(test::wait_until(
		[&] { return sub.seqs("gazed/kiosk-renewed/event/attention").size() >= kEvents; }, 10s));
	const std::vector<int> got = sub.seqs("gazed/kiosk-renewed/event/attention");
	for (int i = 0; i < kEvents; ++i)
		EXPECT_NE(std::find(got.begin(), got.end(), i), got.end()) << "event " << i << " lost";
	EXPECT_EQ(publisher.stats().connects, 1u);
	EXPECT_EQ(publisher.stats().dropped, 0u);
}

TEST_F(MqttTlsTest, ACertificateAboutToEndIsSaidAgainWhileGazedRunsUntilRenewed)
{
	// A client certificate with 2 days left, then renewed on disk for a year
	// while gazed runs.
	ASSERT_EQ(test::run_command("(cd " + dir_ +
				    " && openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key"
				    " -CAcreateserial -out client-ending.pem -days 2)")
			  .exit_code,
		  0);
	daemon::MqttConfig c = config("kiosk-ending");
	c.tls_cert_file = dir_ + "/client-ending.pem";
	c.tls_recheck_s = 0.2;
	StderrCapture log(dir_ + "/gazed.log");
	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(c, error)) << error;
	const std::string ending = "warning: mqtt.tls_cert_file '" + c.tls_cert_file + "': expires on ";
	// Said at start and again at each re-check; the connection works meanwhile.
	ASSERT_TRUE(test::wait_until([&] { return count_lines_with(log.text(), ending, "; renew it") >= 3; }, 5s))
		<< log.text();
	ASSERT_TRUE(test::wait_until([&] { return publisher.stats().connected; }, 10s))
		<< publisher.stats().last_error;
	EXPECT_EQ(publisher.stats().tls_expires, openssl_end(c.tls_cert_file));

	ASSERT_EQ(test::run_command("cp " + dir_ + "/client.pem " + c.tls_cert_file).exit_code, 0);
	const std::int64_t renewed = openssl_end(c.tls_cert_file);
	ASSERT_TRUE(test::wait_until([&] { return publisher.stats().tls_expires == renewed; }, 5s))
		<< publisher.stats().tls_expires << " vs " << renewed;
	const int said = count_lines_with(log.text(), ending, "; renew it");
	std::this_thread::sleep_for(600ms);
	EXPECT_EQ(count_lines_with(log.text(), ending, "; renew it"), said) << log.text();
	EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.tls_ca_file", ""), 0) << log.text();
}

TEST_F(MqttTlsTest, ASecretFileOthersCanReadIsWarnedOfAtStart)
{
	daemon::MqttConfig c = config("kiosk-mode");
	{
		StderrCapture log(dir_ + "/gazed.log");
		daemon::MqttPublisher publisher;
		std::string error;
		ASSERT_TRUE(publisher.start(c, error)) << error;
		EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.", ""), 0) << log.text();
	}
	ASSERT_EQ(::chmod(c.password_file.c_str(), 0640), 0);
	ASSERT_EQ(::chmod(c.tls_key_file.c_str(), 0644), 0);
	StderrCapture log(dir_ + "/gazed.log");
	daemon::MqttPublisher publisher;
	std::string error;
	ASSERT_TRUE(publisher.start(c, error)) << error;
	EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.password_file '" + c.password_file + "': mode 0640",
				   "chmod 600"),
		  1)
		<< log.text();
	EXPECT_EQ(count_lines_with(log.text(), "warning: mqtt.tls_key_file '" + c.tls_key_file + "': mode 0644",
				   "chmod 600"),
		  1)
		<< log.text();
	// It still connects: a warning, not a refusal.
	EXPECT_TRUE(test::wait_until([&] { return publisher.stats().connected; }, 10s))
		<< publisher.stats().last_error;
}

TEST_F(MqttTlsTest, AKeyOrCertificateInTheWrongPlaceIsAConfigError)
{
	daemon::MqttPublisher publisher;
	std::string error;
	daemon::MqttConfig c = config("kiosk-swap");
	c.tls_ca_file = dir_ + "/client.key";
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.tls_ca_file '" + dir_ + "/client.key': no PEM"), std::string::npos)
		<< error;
	c = config("kiosk-swap");
	c.tls_key_file = dir_ + "/client.pem";
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.tls_key_file '" + dir_ + "/client.pem': no PEM"), std::string::npos)
		<< error;
	c = config("kiosk-swap");
	c.tls_cert_file = dir_ + "/passwd";
	EXPECT_FALSE(publisher.start(c, error));
	EXPECT_NE(error.find("mqtt.tls_cert_file"), std::string::npos) << error;
	std::printf("%s\n", error.c_str());
}

} // namespace
} // namespace gazed
