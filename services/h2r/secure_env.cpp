#include "secure_env.h"

#include <cstdlib>

namespace h2r::front {

void AddSecurityOptions(CLI::App* command, bus::Security* security) {
  command->add_option("--secure", security->pki_dir,
                      "DDS Security: run every participant under its identity of this PKI "
                      "(deploy/security/make-pki.sh DIR)");
  command->add_option("--protection", security->protection,
                      "with --secure: authenticated (every topic signed) or encrypted")
      ->check(CLI::IsMember({"authenticated", "encrypted"}))
      ->capture_default_str();
}

bool SecureEnv::Prepare(const bus::Security& security, uint32_t domain,
                        const std::string& base_uri, const std::vector<std::string>& programs,
                        const std::string& self, std::string* error) {
  uri_.clear();
  self_ = self;
  if (!security.enabled()) return true;
  std::vector<std::string> identities;
  for (const std::string& p : programs) identities.push_back(bus::IdentityOf(p));
  if (!self.empty()) identities.push_back(self);
  for (const std::string& id : identities) {
    if (uri_.contains(id)) continue;
    std::string xml;
    if (!bus::SecurityXml(security, id, &xml, error)) return false;
    std::string why;
    if (!bus::CheckIdentity(domain, xml, &why)) {
      *error = "identity '" + id + "' of " + security.pki_dir + " (" + security.protection +
               ") cannot join DDS domain " + std::to_string(domain) + ": " + why;
      return false;
    }
    uri_[id] = bus::SecureUri(base_uri, xml);
  }
  return true;
}

std::vector<std::string> SecureEnv::ChildEnv(const std::string& program) const {
  const auto it = uri_.find(bus::IdentityOf(program));
  if (it == uri_.end()) return {};
  return {"CYCLONEDDS_URI=" + it->second};
}

void SecureEnv::ApplySelf() const {
  const auto it = uri_.find(self_);
  if (it != uri_.end()) setenv("CYCLONEDDS_URI", it->second.c_str(), 1);
}

}  // namespace h2r::front
