#include "bus/security.h"

#include <dlfcn.h>

#include <filesystem>
#include <mutex>

#include "dds/dds.h"

namespace h2r::bus {
namespace {

namespace fs = std::filesystem;

// Cyclone's messages while an identity is checked (its log sink is process-wide).
struct LogCapture {
  std::mutex mu;
  std::string text;
};

void CaptureLog(void* ptr, const dds_log_data_t* data) {
  auto* capture = static_cast<LogCapture*>(ptr);
  std::lock_guard lock(capture->mu);
  std::string line(data->message, data->size);
  while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
  if (line.empty()) return;
  if (!capture->text.empty()) capture->text += "; ";
  capture->text += line;
}

}  // namespace

bool CheckProtection(const std::string& protection, std::string* error) {
  if (protection == "authenticated" || protection == "encrypted") return true;
  *error = "protection must be 'authenticated' or 'encrypted', not '" + protection + "'";
  return false;
}

std::string IdentityOf(const std::string& program) {
  const std::string name = fs::path(program).filename().string();
  return name.rfind("h2r-", 0) == 0 ? name.substr(4) : name;
}

std::string SecurityPluginDir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&dds_create_participant), &info) == 0 ||
      info.dli_fname == nullptr) {
    return "";
  }
  std::error_code ec;
  const fs::path lib = fs::canonical(info.dli_fname, ec);
  if (ec) return "";
  for (const fs::path& dir : {lib.parent_path(), lib.parent_path() / "libddsc0debian"}) {
    if (fs::exists(dir / "libdds_security_auth.so", ec)) return dir.string();
  }
  return "";
}

bool SecurityXml(const Security& s, const std::string& identity, std::string* xml,
                 std::string* error) {
  if (!CheckProtection(s.protection, error)) return false;
  const std::string plugins = SecurityPluginDir();
  if (plugins.empty()) {
    *error = "Cyclone DDS security plugins (libdds_security_auth.so) not found next to libddsc "
             "(Debian: package libddsc0debian)";
    return false;
  }
  std::error_code ec;
  const fs::path pki = fs::absolute(s.pki_dir, ec);
  if (!fs::is_directory(pki, ec)) {
    *error = s.pki_dir + ": no such PKI directory (make one with deploy/security/make-pki.sh)";
    return false;
  }
  const fs::path id = pki / identity;
  if (!fs::is_directory(id, ec)) {
    *error = s.pki_dir + ": no identity '" + identity + "' (no directory " + id.string() + ")";
    return false;
  }
  const std::pair<const char*, fs::path> files[] = {
      {"identity CA", pki / "identity_ca.pem"},
      {"permissions CA", pki / "permissions_ca.pem"},
      {"governance", pki / ("governance-" + s.protection + ".p7s")},
      {"identity certificate", id / "cert.pem"},
      {"private key", id / "key.pem"},
      {"permissions", id / "permissions.p7s"}};
  for (const auto& [what, path] : files) {
    if (!fs::is_regular_file(path, ec)) {
      *error = "identity '" + identity + "': no " + what + " " + path.string();
      return false;
    }
  }
  auto uri = [](const fs::path& p) { return "file:" + p.string(); };
  auto library = [&](const char* name, const char* init, const char* fini) {
    return std::string("<Library path=\"") + plugins + "/libdds_security_" + name +
           ".so\" initFunction=\"" + init + "\" finalizeFunction=\"" + fini + "\"/>";
  };
  *xml = "<CycloneDDS><Domain Id=\"any\"><Security>"
         "<Authentication>" +
         library("auth", "init_authentication", "finalize_authentication") +
         "<IdentityCertificate>" + uri(id / "cert.pem") + "</IdentityCertificate>"
         "<IdentityCA>" + uri(pki / "identity_ca.pem") + "</IdentityCA>"
         "<PrivateKey>" + uri(id / "key.pem") + "</PrivateKey>"
         "</Authentication>"
         "<AccessControl>" +
         library("ac", "init_access_control", "finalize_access_control") +
         "<PermissionsCA>" + uri(pki / "permissions_ca.pem") + "</PermissionsCA>"
         "<Governance>" + uri(pki / ("governance-" + s.protection + ".p7s")) + "</Governance>"
         "<Permissions>" + uri(id / "permissions.p7s") + "</Permissions>"
         "</AccessControl>"
         "<Cryptographic>" +
         library("crypto", "init_crypto", "finalize_crypto") +
         "</Cryptographic>"
         "</Security></Domain></CycloneDDS>";
  return true;
}

std::string SecureUri(const std::string& base_uri, const std::string& security_xml) {
  return base_uri.empty() ? security_xml : base_uri + "," + security_xml;
}

bool CheckIdentity(uint32_t domain, const std::string& security_xml, std::string* error) {
  const std::string quiet =
      "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface "
      "address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>"
      "<Discovery><ParticipantIndex>none</ParticipantIndex></Discovery>"
      "<Tracing><Verbosity>none</Verbosity></Tracing></Domain></CycloneDDS>";
  LogCapture capture;
  dds_set_log_sink(&CaptureLog, &capture);
  const dds_entity_t d = dds_create_domain(domain, SecureUri(quiet, security_xml).c_str());
  dds_entity_t pp = d;
  if (d >= 0) pp = dds_create_participant(domain, nullptr, nullptr);
  if (pp >= 0) dds_delete(pp);
  if (d >= 0) dds_delete(d);
  dds_set_log_sink(nullptr, nullptr);
  if (pp >= 0) return true;
  std::lock_guard lock(capture.mu);
  *error = std::string(dds_strretcode(pp)) +
           (capture.text.empty() ? "" : " (Cyclone DDS: " + capture.text + ")");
  // Cyclone does not say which signed document failed.
  if (capture.text.find("PKCS7") != std::string::npos) {
    *error += "; the governance or permissions file is not signed by the permissions CA as it is "
              "(changed after signing, or signed by another PKI)";
  }
  return false;
}

}  // namespace h2r::bus
