// DDS Security for one process: the Cyclone configuration that gives it an identity of a
// study's PKI (deploy/security/make-pki.sh, docs/security.md). Cyclone's C API needs nothing
// else: the `<Security>` element of its configuration loads the authentication, access
// control and cryptography plugins, and every entity of the participant is then authenticated
// and checked against the identity's signed permissions.
//
// A PKI directory holds identity_ca.pem, permissions_ca.pem, governance-<protection>.p7s and
// one directory per identity with cert.pem, key.pem and permissions.p7s.
#pragma once

#include <cstdint>
#include <string>

namespace h2r::bus {

struct Security {
  std::string pki_dir;                       // "" : security off
  std::string protection = "authenticated";  // "authenticated" (signed) or "encrypted"
  bool enabled() const { return !pki_dir.empty(); }
};

// False with *error when `protection` is neither "authenticated" nor "encrypted".
bool CheckProtection(const std::string& protection, std::string* error);

// The identity a program runs under: "h2r-corrector" -> "corrector" (the service binaries),
// other names unchanged ("study", "replay").
std::string IdentityOf(const std::string& program);

// The `<Security>` configuration of `identity`, as a Cyclone XML document to append to a
// CYCLONEDDS_URI (see SecureUri). False with *error naming the file when the PKI lacks one
// (or the plugins are not installed).
bool SecurityXml(const Security& security, const std::string& identity, std::string* xml,
                 std::string* error);

// `base_uri` (a CYCLONEDDS_URI: "file://..." or XML) with `security_xml` merged after it.
std::string SecureUri(const std::string& base_uri, const std::string& security_xml);

// Makes a participant on `domain` under `security_xml` (SecurityXml) and deletes it: Cyclone
// checks the identity (certificate chain and validity, private key, governance and
// permissions signatures and validity, that they cover the domain) when a participant is
// made. It runs on loopback with no peers, so nobody on the domain sees it. False with
// *error holding Cyclone's own reasons.
bool CheckIdentity(uint32_t domain, const std::string& security_xml, std::string* error);

// Where Cyclone's security plugins are (libdds_security_auth.so and the others): next to
// libddsc, or in Debian's libddsc0debian/ beside it. "" when not found.
std::string SecurityPluginDir();

}  // namespace h2r::bus
