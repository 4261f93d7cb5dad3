// DDS Security for what the front end starts: each program's identity of a study's PKI, handed
// to it through its CYCLONEDDS_URI, made in this one place for `h2r launch`, `h2r study` and
// `h2r replay` (docs/security.md). Each identity is checked before anything starts, so that a
// missing or expired certificate or a bad governance file is one readable error, not a service
// that dies or a study that waits for peers that can never match.
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "bus/security.h"

namespace h2r::front {

// --secure DIR and --protection on a command.
void AddSecurityOptions(CLI::App* command, bus::Security* security);

class SecureEnv final {
 public:
  // With security on: the configuration of every program's identity (IdentityOf(program))
  // and of `self` ("" : none) over `base_uri`, each checked on `domain`. False with *error
  // ("identity 'corrector': ...") on the first that fails. With security off: true, and
  // nothing changes.
  bool Prepare(const bus::Security& security, uint32_t domain, const std::string& base_uri,
               const std::vector<std::string>& programs, const std::string& self,
               std::string* error);
  // The environment a child `program` gets: {"CYCLONEDDS_URI=..."}, or {} with security off.
  std::vector<std::string> ChildEnv(const std::string& program) const;
  // Sets this process's CYCLONEDDS_URI to `self`'s identity (nothing with security off).
  void ApplySelf() const;

 private:
  std::map<std::string, std::string> uri_;  // identity -> CYCLONEDDS_URI
  std::string self_;
};

}  // namespace h2r::front
