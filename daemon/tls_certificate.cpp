#include "daemon/tls_certificate.h"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace gazed::daemon {

namespace {

int base64_value(char c)
{
	if (c >= 'A' && c <= 'Z')
		return c - 'A';
	if (c >= 'a' && c <= 'z')
		return c - 'a' + 26;
	if (c >= '0' && c <= '9')
		return c - '0' + 52;
	if (c == '+')
		return 62;
	if (c == '/')
		return 63;
	return -1;
}

bool base64_decode(const std::string &text, std::vector<std::uint8_t> &out, std::string &error)
{
	out.clear();
	std::uint32_t bits = 0;
	int nbits = 0, padding = 0;
	for (char c : text) {
		if (c == ' ' || c == '\t' || c == '\r' || c == '\n')
			continue;
		if (c == '=') {
			++padding;
			continue;
		}
		const int v = base64_value(c);
		if (v < 0 || padding > 0) {
			error = padding > 0 ? "base64 goes on after its '=' padding"
					    : std::string("'") + c + "' is not base64";
			return false;
		}
		bits = (bits << 6) | static_cast<std::uint32_t>(v);
		nbits += 6;
		if (nbits >= 8) {
			nbits -= 8;
			out.push_back(static_cast<std::uint8_t>(bits >> nbits));
		}
	}
	if (padding > 2 || nbits >= 6) {
		error = "the base64 is cut short";
		return false;
	}
	return true;
}

// One DER element: tag and the bounds of its contents in the buffer.
struct Der {
	std::uint8_t tag = 0;
	std::size_t begin = 0, end = 0;
};

bool read_der(const std::vector<std::uint8_t> &b, std::size_t at, std::size_t limit, Der &out)
{
	if (at + 2 > limit)
		return false;
	out.tag = b[at];
	std::size_t length = b[at + 1];
	std::size_t pos = at + 2;
	if (length & 0x80) {
		const std::size_t n = length & 0x7f;
		if (n == 0 || n > 4 || pos + n > limit)
			return false;
		length = 0;
		for (std::size_t i = 0; i < n; ++i)
			length = (length << 8) | b[pos + i];
		pos += n;
	}
	if (length > limit - pos)
		return false;
	out.begin = pos;
	out.end = pos + length;
	return true;
}

// Days from 1970-01-01 of a proleptic Gregorian date (H. Hinnant's
// days_from_civil).
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d)
{
	y -= m <= 2;
	const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
	const unsigned yoe = static_cast<unsigned>(y - era * 400);
	const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
	const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
	return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

// UTCTime YYMMDDHHMMSSZ (YY < 50: 20YY, RFC 5280 4.1.2.5.1) or
// GeneralizedTime YYYYMMDDHHMMSSZ.
bool read_time(const std::vector<std::uint8_t> &b, const Der &e, std::int64_t &seconds)
{
	const std::size_t digits = e.tag == 0x17 ? 12 : e.tag == 0x18 ? 14 : 0;
	if (digits == 0 || e.end - e.begin != digits + 1 || b[e.end - 1] != 'Z')
		return false;
	int v[14];
	for (std::size_t i = 0; i < digits; ++i) {
		if (b[e.begin + i] < '0' || b[e.begin + i] > '9')
			return false;
		v[i] = b[e.begin + i] - '0';
	}
	const int *p = v;
	int year;
	if (e.tag == 0x17) {
		year = v[0] * 10 + v[1];
		year += year < 50 ? 2000 : 1900;
		p += 2;
	} else {
		year = v[0] * 1000 + v[1] * 100 + v[2] * 10 + v[3];
		p += 4;
	}
	const int month = p[0] * 10 + p[1], day = p[2] * 10 + p[3];
	const int hour = p[4] * 10 + p[5], minute = p[6] * 10 + p[7], second = p[8] * 10 + p[9];
	if (month < 1 || month > 12 || day < 1 || day > 31 || hour > 23 || minute > 59 || second > 60)
		return false;
	seconds = days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day)) * 86400 +
		  hour * 3600 + minute * 60 + second;
	return true;
}

// Certificate ::= SEQUENCE { tbsCertificate SEQUENCE { [0] version OPTIONAL,
// serialNumber, signature, issuer, validity SEQUENCE { notBefore, notAfter }, ...
bool read_validity(const std::vector<std::uint8_t> &der, CertificateValidity &out, std::string &error)
{
	Der certificate, tbs, e;
	if (!read_der(der, 0, der.size(), certificate) || certificate.tag != 0x30 ||
	    !read_der(der, certificate.begin, certificate.end, tbs) || tbs.tag != 0x30) {
		error = "its DER is not a certificate (or is cut short)";
		return false;
	}
	std::size_t at = tbs.begin;
	if (!read_der(der, at, tbs.end, e)) {
		error = "its DER is cut short";
		return false;
	}
	if (e.tag == 0xa0) {
		at = e.end;
		if (!read_der(der, at, tbs.end, e)) {
			error = "its DER is cut short";
			return false;
		}
	}
	// serialNumber, signature, issuer
	const std::uint8_t expected[3] = { 0x02, 0x30, 0x30 };
	for (int i = 0; i < 3; ++i) {
		if (i > 0 && !read_der(der, at, tbs.end, e)) {
			error = "its DER is cut short";
			return false;
		}
		if (e.tag != expected[i]) {
			error = "its DER is not a certificate";
			return false;
		}
		at = e.end;
	}
	Der validity, before, after;
	if (!read_der(der, at, tbs.end, validity) || validity.tag != 0x30 ||
	    !read_der(der, validity.begin, validity.end, before) ||
	    !read_der(der, before.end, validity.end, after) || !read_time(der, before, out.not_before) ||
	    !read_time(der, after, out.not_after)) {
		error = "its validity dates cannot be read";
		return false;
	}
	return true;
}

bool is_certificate_marker(const std::string &line, const char *kind)
{
	const std::string head = std::string("-----") + kind + " ";
	const std::string tail = "CERTIFICATE-----";
	return line.rfind(head, 0) == 0 && line.size() >= head.size() + tail.size() &&
	       line.compare(line.size() - tail.size(), tail.size(), tail) == 0;
}

} // namespace

bool parse_pem_certificates(const std::string &text, std::vector<CertificateValidity> &out,
			    std::string &error, std::size_t max_certificates)
{
	out.clear();
	std::istringstream in(text);
	std::string line, body;
	bool inside = false;
	std::vector<std::uint8_t> der;
	while (std::getline(in, line) && out.size() < max_certificates) {
		if (!line.empty() && line.back() == '\r')
			line.pop_back();
		if (!inside) {
			if (is_certificate_marker(line, "BEGIN")) {
				inside = true;
				body.clear();
			}
			continue;
		}
		if (!is_certificate_marker(line, "END")) {
			body += line;
			continue;
		}
		inside = false;
		const std::string which = "certificate " + std::to_string(out.size() + 1);
		std::string why;
		CertificateValidity v;
		if (!base64_decode(body, der, why) || !read_validity(der, v, why)) {
			error = which + ": " + why;
			return false;
		}
		out.push_back(v);
	}
	if (inside) {
		error = "certificate " + std::to_string(out.size() + 1) + ": no END line (the file is cut short)";
		return false;
	}
	if (out.empty()) {
		error = "no PEM certificate in it";
		return false;
	}
	return true;
}

bool read_pem_certificates(const std::string &path, std::vector<CertificateValidity> &out,
			   std::string &error, std::size_t max_certificates)
{
	std::ifstream in(path);
	if (!in) {
		error = "cannot be read";
		return false;
	}
	std::ostringstream text;
	text << in.rdbuf();
	return parse_pem_certificates(text.str(), out, error, max_certificates);
}

std::string format_utc(std::int64_t seconds)
{
	// civil_from_days (H. Hinnant), the inverse of days_from_civil.
	std::int64_t days = seconds / 86400, rest = seconds % 86400;
	if (rest < 0) {
		rest += 86400;
		--days;
	}
	const std::int64_t z = days + 719468;
	const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
	const unsigned doe = static_cast<unsigned>(z - era * 146097);
	const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
	const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
	const unsigned mp = (5 * doy + 2) / 153;
	const unsigned d = doy - (153 * mp + 2) / 5 + 1;
	const unsigned m = mp < 10 ? mp + 3 : mp - 9;
	const std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2);
	char text[48];
	std::snprintf(text, sizeof(text), "%04lld-%02u-%02u %02d:%02d:%02d UTC", static_cast<long long>(y), m, d,
		      static_cast<int>(rest / 3600), static_cast<int>(rest / 60 % 60), static_cast<int>(rest % 60));
	return text;
}

std::string certificate_date_problem(const CertificateValidity &c, std::int64_t now, int warn_days)
{
	if (now > c.not_after)
		return "expired on " + format_utc(c.not_after) + "; the connection will be refused until it is renewed";
	if (now < c.not_before)
		return "not valid before " + format_utc(c.not_before) + ", and the clock says " + format_utc(now) +
		       " (is the clock set? a board without a real-time clock is wrong until NTP has run); "
		       "TLS refuses the certificate until then";
	const std::int64_t left = c.not_after - now;
	if (left <= static_cast<std::int64_t>(warn_days) * 86400) {
		const long long days = left / 86400;
		return "expires on " + format_utc(c.not_after) + ", in " +
		       (days > 0 ? std::to_string(days) + (days == 1 ? " day" : " days")
				 : std::string("less than a day")) +
		       "; renew it before then";
	}
	return "";
}

} // namespace gazed::daemon
