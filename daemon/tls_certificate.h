// The validity periods of the X.509 certificates in a PEM file, read from
// their DER (RFC 5280 section 4.1: Certificate, tbsCertificate, validity)
// without OpenSSL's headers. gazed reads its [mqtt] TLS files with it at
// start, so that a broken file is a config error there, and an expired
// certificate, one about to expire, or a board clock that is not set yet (a
// Raspberry Pi has no real-time clock until NTP has run; TLS refuses every
// certificate before then) is said in the log before the broker refuses the
// connection for it (docs/MQTT.md, "Certificate dates").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gazed::daemon {

struct CertificateValidity {
	std::int64_t not_before = 0;    // seconds since 1970-01-01 UTC
	std::int64_t not_after = 0;
};

// Every certificate block (a "-----BEGIN ...CERTIFICATE-----" line to its
// END line) of the file, in order, at most max_certificates (a system CA
// bundle has about 150). False with error when the file cannot be read, has
// no such block, or a block's base64 or DER is broken; the error names the
// block (1-based) and what is wrong, not the path (the caller has it).
bool read_pem_certificates(const std::string &path, std::vector<CertificateValidity> &out,
			   std::string &error, std::size_t max_certificates = 1000);

// The same for PEM text in memory.
bool parse_pem_certificates(const std::string &text, std::vector<CertificateValidity> &out,
			    std::string &error, std::size_t max_certificates = 1000);

// What is wrong with the certificate's dates at now (seconds since 1970
// UTC): "" when it is valid for more than warn_days days; else a sentence
// that says it has expired, expires soon, or is not valid yet (with the
// clock's own time, which is the likelier fault on a board without a
// real-time clock).
std::string certificate_date_problem(const CertificateValidity &certificate, std::int64_t now,
				     int warn_days);

// "2026-12-25 07:56:08 UTC".
std::string format_utc(std::int64_t seconds);

} // namespace gazed::daemon
