// The certificate dates gazed checks in its [mqtt] TLS files, read from
// certificates the openssl command makes (against the dates openssl itself
// prints), and the file faults that are config errors at start.
#include <ctime>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/tls_certificate.h"
#include "tests/support/run_command.h"

namespace gazed {
namespace {

using daemon::CertificateValidity;

class TlsCertificateTest : public ::testing::Test {
protected:
	void SetUp() override
	{
		if (test::run_command("command -v openssl").exit_code != 0)
			GTEST_SKIP() << "openssl is not installed (apt-get install openssl)";
		dir_ = test::make_temp_dir();
	}
	void TearDown() override
	{
		if (!dir_.empty())
			std::system(("rm -rf " + dir_).c_str());
	}

	// A self-signed EC certificate valid for days from now (negative: ended
	// that long ago, as `openssl x509 -days -1` makes it).
	std::string make(const std::string &name, int days)
	{
		const std::string key = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
		const test::CommandResult r = test::run_command(
			"(cd " + dir_ + " && openssl req " + key + " -keyout " + name + ".key -out " + name +
			".csr -subj /CN=" + name + " && openssl x509 -req -in " + name + ".csr -key " + name +
			".key -days " + std::to_string(days) + " -out " + name + ".pem)");
		EXPECT_EQ(r.exit_code, 0) << r.err;
		return dir_ + "/" + name + ".pem";
	}

	// openssl's own reading of a date ("startdate" or "enddate").
	static std::int64_t openssl_date(const std::string &path, const std::string &which)
	{
		const test::CommandResult r =
			test::run_command("openssl x509 -in " + path + " -noout -" + which + " -dateopt iso_8601");
		// notAfter=2027-01-04 07:56:08Z
		std::tm tm{};
		const std::size_t eq = r.out.find('=');
		if (eq == std::string::npos || !strptime(r.out.c_str() + eq + 1, "%Y-%m-%d %H:%M:%S", &tm))
			return -1;
		return static_cast<std::int64_t>(timegm(&tm));
	}

	std::string dir_;
};

TEST_F(TlsCertificateTest, ReadsTheDatesOpensslWrote)
{
	// 2 days: UTCTime; 20000 days (past 2049): GeneralizedTime.
	for (const int days : { 2, 20000 }) {
		const std::string path = make("c" + std::to_string(days), days);
		std::vector<CertificateValidity> certificates;
		std::string error;
		ASSERT_TRUE(daemon::read_pem_certificates(path, certificates, error)) << error;
		ASSERT_EQ(certificates.size(), 1u);
		EXPECT_EQ(certificates[0].not_before, openssl_date(path, "startdate"));
		EXPECT_EQ(certificates[0].not_after, openssl_date(path, "enddate"));
		EXPECT_EQ(certificates[0].not_after - certificates[0].not_before, std::int64_t(days) * 86400);
		std::printf("%d days: %s to %s\n", days, daemon::format_utc(certificates[0].not_before).c_str(),
			    daemon::format_utc(certificates[0].not_after).c_str());
	}
}

TEST_F(TlsCertificateTest, ABundleGivesEachCertificateInOrder)
{
	const std::string a = make("a", 3), b = make("b", 400);
	// A key between them, as a combined file may have: not a certificate.
	ASSERT_EQ(test::run_command("(cat " + a + " " + dir_ + "/a.key " + b + " > " + dir_ + "/bundle.pem)").exit_code,
		  0);
	std::vector<CertificateValidity> certificates;
	std::string error;
	ASSERT_TRUE(daemon::read_pem_certificates(dir_ + "/bundle.pem", certificates, error)) << error;
	ASSERT_EQ(certificates.size(), 2u);
	EXPECT_EQ(certificates[0].not_after, openssl_date(a, "enddate"));
	EXPECT_EQ(certificates[1].not_after, openssl_date(b, "enddate"));
	ASSERT_TRUE(daemon::read_pem_certificates(dir_ + "/bundle.pem", certificates, error, 1)) << error;
	EXPECT_EQ(certificates.size(), 1u);
}

TEST_F(TlsCertificateTest, ABrokenFileIsAnErrorNamingTheCertificateAndTheFault)
{
	const std::string pem = test::read_file(make("good", 10));
	std::vector<CertificateValidity> certificates;
	std::string error;

	// Cut in half: no END line.
	EXPECT_FALSE(daemon::parse_pem_certificates(pem.substr(0, pem.size() / 2), certificates, error));
	EXPECT_EQ(error, "certificate 1: no END line (the file is cut short)");

	// The second of two has a character that is not base64.
	std::string bad = pem;
	bad[bad.find('\n') + 5] = '!';
	EXPECT_FALSE(daemon::parse_pem_certificates(pem + bad, certificates, error));
	EXPECT_EQ(error, "certificate 2: '!' is not base64");

	// Lines lost from the middle: the DER ends before its own length.
	const std::size_t body = pem.find('\n') + 1;
	std::string cut = pem.substr(0, body) + pem.substr(body + 2 * 65);
	EXPECT_FALSE(daemon::parse_pem_certificates(cut, certificates, error));
	EXPECT_NE(error.find("certificate 1: its DER"), std::string::npos) << error;

	// A key alone.
	EXPECT_FALSE(daemon::read_pem_certificates(dir_ + "/good.key", certificates, error));
	EXPECT_EQ(error, "no PEM certificate in it");
	EXPECT_FALSE(daemon::read_pem_certificates(dir_ + "/missing.pem", certificates, error));
	EXPECT_EQ(error, "cannot be read");
	// Nothing was kept from a failed read.
	EXPECT_TRUE(certificates.empty());
}

TEST_F(TlsCertificateTest, DateProblemsAreSaidWithTheDates)
{
	std::vector<CertificateValidity> c;
	std::string error;
	ASSERT_TRUE(daemon::read_pem_certificates(make("expired", -1), c, error)) << error;
	const std::int64_t now = static_cast<std::int64_t>(std::time(nullptr));
	std::string problem = daemon::certificate_date_problem(c[0], now, 30);
	EXPECT_EQ(problem.rfind("expired on " + daemon::format_utc(c[0].not_after), 0), 0u) << problem;

	// An hour after it was made: 1 day and 23 hours left.
	ASSERT_TRUE(daemon::read_pem_certificates(make("soon", 2), c, error)) << error;
	const std::int64_t hour_later = c[0].not_before + 3600;
	problem = daemon::certificate_date_problem(c[0], hour_later, 30);
	EXPECT_EQ(problem, "expires on " + daemon::format_utc(c[0].not_after) + ", in 1 day; renew it before then");
	EXPECT_EQ(daemon::certificate_date_problem(c[0], hour_later, 1), "");
	problem = daemon::certificate_date_problem(c[0], c[0].not_after - 60, 30);
	EXPECT_NE(problem.find(", in less than a day;"), std::string::npos) << problem;

	ASSERT_TRUE(daemon::read_pem_certificates(make("year", 365), c, error)) << error;
	EXPECT_EQ(daemon::certificate_date_problem(c[0], c[0].not_before, 30), "");
	// A board whose clock is still at its last shutdown, a week back.
	const std::int64_t week_back = c[0].not_before - 7 * 86400;
	problem = daemon::certificate_date_problem(c[0], week_back, 30);
	EXPECT_EQ(problem.rfind("not valid before " + daemon::format_utc(c[0].not_before) +
					", and the clock says " + daemon::format_utc(week_back),
				0),
		  0u)
		<< problem;
	EXPECT_NE(problem.find("is the clock set?"), std::string::npos) << problem;
}

TEST(FormatUtc, KnownDates)
{
	EXPECT_EQ(daemon::format_utc(0), "1970-01-01 00:00:00 UTC");
	EXPECT_EQ(daemon::format_utc(951782400), "2000-02-29 00:00:00 UTC");
	EXPECT_EQ(daemon::format_utc(-1), "1969-12-31 23:59:59 UTC");
	EXPECT_EQ(daemon::format_utc(3502915199), "2080-12-31 23:59:59 UTC");
}

} // namespace
} // namespace gazed
