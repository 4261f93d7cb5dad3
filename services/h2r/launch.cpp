#include "launch.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <thread>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "secure_env.h"
#include "study.h"
#include "supervisor.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

std::string Line(const YAML::Node& n) { return std::to_string(n.Mark().line + 1); }

bool KnownService(const std::string& name) {
  for (const std::string& a : AllServices()) {
    if (a == name) return true;
  }
  return false;
}

std::string ServiceList() {
  std::string s;
  for (const std::string& a : AllServices()) s += " " + a;
  return s;
}

// Checks that every key of map `node` is one of `keys`; *error names the first that is not.
bool OnlyKeys(const YAML::Node& node, const std::set<std::string>& keys, const std::string& where,
              std::string* error) {
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (!keys.contains(key)) {
      std::string known;
      for (const std::string& k : keys) known += " " + k;
      *error = where + ":" + Line(kv.first) + ": unknown key '" + key + "' (known:" + known + ")";
      return false;
    }
  }
  return true;
}

std::string LoopbackXmlPath() {
  return std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml";
}

}  // namespace

bool LoadManifest(const std::string& path, Manifest* m, std::string* error) {
  *m = Manifest{};
  m->path = path;
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    *error = path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg;
    return false;
  }
  if (!root.IsMap()) {
    *error = path + ": a manifest is a map with 'hosts' and 'services'";
    return false;
  }
  if (!OnlyKeys(root, {"domain", "cyclonedds", "hosts", "services", "security"}, path, error)) {
    return false;
  }
  const fs::path dir = fs::absolute(path).parent_path();
  try {
    if (root["domain"]) {
      const int d = root["domain"].as<int>();
      if (d < 0 || d > 230) {
        *error = path + ":" + Line(root["domain"]) + ": domain must be 0..230";
        return false;
      }
      m->domain = static_cast<uint32_t>(d);
    }
    if (root["cyclonedds"]) {
      const std::string c = root["cyclonedds"].as<std::string>();
      if (c == "loopback" || c == "unicast") {
        m->cyclonedds = c;
      } else {
        const fs::path p = fs::path(c).is_absolute() ? fs::path(c) : dir / c;
        if (!fs::exists(p)) {
          *error = path + ":" + Line(root["cyclonedds"]) +
                   ": cyclonedds must be loopback, unicast or an existing XML file; no " +
                   p.string();
          return false;
        }
        m->cyclonedds = p.string();
      }
    }
    if (const YAML::Node sec = root["security"]) {
      if (!sec.IsMap() || !sec["pki"]) {
        *error = path + ":" + Line(sec) + ": security must be a map with 'pki' (and 'protection')";
        return false;
      }
      if (!OnlyKeys(sec, {"pki", "protection"}, path, error)) return false;
      const fs::path p(sec["pki"].as<std::string>());
      m->security.pki_dir = (p.is_absolute() ? p : dir / p).string();
      if (sec["protection"]) m->security.protection = sec["protection"].as<std::string>();
      std::string why;
      if (!bus::CheckProtection(m->security.protection, &why)) {
        *error = path + ":" + Line(sec["protection"]) + ": " + why;
        return false;
      }
    }
    const YAML::Node hosts = root["hosts"];
    if (!hosts || !hosts.IsMap() || hosts.size() == 0) {
      *error = path + ": 'hosts' must map each host group to {address: ...}";
      return false;
    }
    for (const auto& kv : hosts) {
      const std::string group = kv.first.as<std::string>();
      const std::string where = path + ":" + Line(kv.first);
      if (!kv.second.IsMap()) {
        *error = where + ": host group '" + group + "' must be a map with 'address'";
        return false;
      }
      if (!OnlyKeys(kv.second, {"address"}, path, error)) return false;
      const std::string address = kv.second["address"] ? kv.second["address"].as<std::string>() : "";
      if (address.empty() && m->cyclonedds == "unicast") {
        *error = where + ": host group '" + group + "' needs an address for unicast discovery";
        return false;
      }
      m->hosts.emplace_back(group, address);
    }
    const YAML::Node services = root["services"];
    if (!services || !services.IsSequence() || services.size() == 0) {
      *error = path + ": 'services' must be a list of {service, host, args, config}";
      return false;
    }
    for (const YAML::Node& s : services) {
      const std::string where = path + ":" + Line(s);
      if (!s.IsMap()) {
        *error = where + ": each service is a map with 'service' and 'host'";
        return false;
      }
      if (!OnlyKeys(s, {"service", "host", "args", "config"}, path, error)) return false;
      ManifestService ms;
      ms.line = s.Mark().line + 1;
      if (!s["service"] || !s["host"]) {
        *error = where + ": a service entry needs 'service' and 'host'";
        return false;
      }
      ms.service = s["service"].as<std::string>();
      if (ms.service.rfind("h2r-", 0) != 0) ms.service = "h2r-" + ms.service;
      if (!KnownService(ms.service)) {
        *error = path + ":" + Line(s["service"]) + ": unknown service '" +
                 s["service"].as<std::string>() + "' (services:" + ServiceList() + ")";
        return false;
      }
      ms.host = s["host"].as<std::string>();
      bool known_host = false;
      for (const auto& [g, a] : m->hosts) known_host |= g == ms.host;
      if (!known_host) {
        *error = path + ":" + Line(s["host"]) + ": host group '" + ms.host +
                 "' is not under 'hosts'";
        return false;
      }
      if (const YAML::Node args = s["args"]) {
        if (!args.IsSequence()) {
          *error = path + ":" + Line(args) + ": args must be a list of strings";
          return false;
        }
        for (const YAML::Node& a : args) ms.args.push_back(a.as<std::string>());
      }
      if (const YAML::Node config = s["config"]) {
        if (config.IsMap()) {
          YAML::Emitter out;
          out << config;
          ms.config_yaml = out.c_str();
        } else if (config.IsScalar()) {
          const fs::path p = fs::path(config.as<std::string>()).is_absolute()
                                 ? fs::path(config.as<std::string>())
                                 : dir / config.as<std::string>();
          if (!fs::exists(p)) {
            *error = path + ":" + Line(config) + ": no configuration file " + p.string();
            return false;
          }
          ms.config_path = p.string();
        } else {
          *error = path + ":" + Line(config) + ": config must be a map or a file path";
          return false;
        }
      }
      m->services.push_back(std::move(ms));
    }
  } catch (const YAML::Exception& e) {
    *error = path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  return true;
}

bool UnicastCycloneXml(const Manifest& m, const std::string& group, std::string* xml,
                       std::string* error) {
  std::string address;
  for (const auto& [g, a] : m.hosts) {
    if (g == group) address = a;
  }
  if (address.empty()) {
    *error = m.path + ": no host group '" + group + "' with an address";
    return false;
  }
  const std::string tpl_path = std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/multi-host.xml";
  std::ifstream in(tpl_path);
  if (!in) {
    *error = tpl_path + ": cannot open the multi-host template";
    return false;
  }
  std::string text((std::istreambuf_iterator<char>(in)), {});
  std::string peers;
  std::set<std::string> seen;
  for (const auto& [g, a] : m.hosts) {
    if (seen.insert(a).second) peers += "        <Peer address=\"" + a + "\"/>\n";
  }
  if (!peers.empty()) peers.pop_back();
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"@H2R_ADDRESS@", address},
                                   {"@H2R_PEERS@", peers}}) {
    const size_t at = text.find(key);
    if (at == std::string::npos) {
      *error = tpl_path + ": template lacks " + key;
      return false;
    }
    text.replace(at, key.size(), value);
  }
  *xml = text;
  return true;
}

int RunLaunch(const LaunchOptions& o) {
  bus::ShutdownSignal shutdown;
  for (const std::string& s : o.services) {
    if (!KnownService(s)) {
      std::cerr << "h2r launch: unknown service '" << s << "'; services:" << ServiceList() << "\n";
      return bus::kExitUsage;
    }
  }
  std::string error;
  uint32_t domain = o.domain;
  std::vector<ChildSpec> specs;
  const std::string bin = BinDir();
  std::string cyclone_uri = "file://" + LoopbackXmlPath();
  std::string cyclone_xml;  // generated configuration, written next to the logs
  bool uri_from_env = false;
  std::vector<std::string> temp_files;
  bus::Security security = o.security;
  auto cleanup = [&] {
    for (const std::string& f : temp_files) std::remove(f.c_str());
  };
  const std::string run_dir = !o.log_dir.empty() ? o.log_dir : fs::temp_directory_path().string();
  const std::string tag = o.log_dir.empty() ? "h2r-launch-" + std::to_string(getpid()) + "-" : "";
  if (!o.log_dir.empty()) {
    std::error_code ec;
    fs::create_directories(o.log_dir, ec);
    if (ec || !fs::is_directory(o.log_dir)) {
      std::cerr << "h2r launch: --logs " << o.log_dir << ": cannot make the folder"
                << (ec ? ": " + ec.message() : std::string()) << "\n";
      return bus::kExitUsage;
    }
  }

  if (!o.manifest.empty()) {
    Manifest m;
    if (!LoadManifest(o.manifest, &m, &error)) {
      std::cerr << "h2r launch: " << error << "\n";
      return bus::kExitUsage;
    }
    if (o.host.empty()) {
      std::cerr << "h2r launch: --manifest needs --host GROUP; groups:";
      for (const auto& [g, a] : m.hosts) std::cerr << " " << g;
      std::cerr << "\n";
      return bus::kExitUsage;
    }
    bool group_known = false;
    for (const auto& [g, a] : m.hosts) group_known |= g == o.host;
    if (!group_known) {
      std::cerr << "h2r launch: " << o.manifest << ": no host group '" << o.host << "'; groups:";
      for (const auto& [g, a] : m.hosts) std::cerr << " " << g;
      std::cerr << "\n";
      return bus::kExitUsage;
    }
    if (!o.domain_given) domain = m.domain;
    if (!o.security.enabled()) security = m.security;
    if (m.cyclonedds == "unicast") {
      if (!UnicastCycloneXml(m, o.host, &cyclone_xml, &error)) {
        std::cerr << "h2r launch: " << error << "\n";
        return bus::kExitUsage;
      }
    } else if (m.cyclonedds != "loopback") {
      cyclone_uri = "file://" + m.cyclonedds;
    }
    if (o.print_cyclonedds) {
      if (cyclone_xml.empty()) {
        std::ifstream in(cyclone_uri.substr(7));
        cyclone_xml.assign(std::istreambuf_iterator<char>(in), {});
      }
      std::cout << cyclone_xml;
      return bus::kExitOk;
    }
    if (!cyclone_xml.empty()) {
      const std::string xml_path = run_dir + "/" + tag + "cyclonedds-" + o.host + ".xml";
      if (!o.dry_run) {
        std::ofstream(xml_path) << cyclone_xml;
        if (o.log_dir.empty()) temp_files.push_back(xml_path);
      }
      cyclone_uri = "file://" + xml_path;
    }
    int index = 0;
    for (const ManifestService& s : m.services) {
      ++index;
      if (s.host != o.host) continue;
      if (!o.services.empty() &&
          std::find(o.services.begin(), o.services.end(), s.service) == o.services.end()) {
        continue;
      }
      ChildSpec spec;
      // Two entries of one service in a group (two simulators) get distinct names and logs.
      int same = 0;
      for (const ChildSpec& c : specs) same += c.argv[0] == bin + "/" + s.service;
      spec.name = same ? s.service + "-" + std::to_string(same + 1) : s.service;
      spec.argv = {bin + "/" + s.service, "--domain", std::to_string(domain)};
      if (!s.config_yaml.empty()) {
        const std::string config_path = run_dir + "/" + tag + spec.name + ".yaml";
        if (!o.dry_run) {
          std::ofstream(config_path) << s.config_yaml << "\n";
          if (o.log_dir.empty()) temp_files.push_back(config_path);
        }
        spec.argv.insert(spec.argv.end(), {"--config", config_path});
      } else if (!s.config_path.empty()) {
        spec.argv.insert(spec.argv.end(), {"--config", s.config_path});
      }
      spec.argv.insert(spec.argv.end(), s.args.begin(), s.args.end());
      if (s.service == "h2r-recorder" &&
          std::find(s.args.begin(), s.args.end(), "--out") == s.args.end()) {
        spec.argv.insert(spec.argv.end(), {"--out", o.out_dir});
      }
      specs.push_back(std::move(spec));
    }
    if (specs.empty()) {
      std::cerr << "h2r launch: " << o.manifest << ": host group '" << o.host
                << "' runs no services" << (o.services.empty() ? "" : " of those named") << "\n";
      cleanup();
      return bus::kExitUsage;
    }
  } else {
    if (!o.host.empty() || o.print_cyclonedds) {
      std::cerr << "h2r launch: --host and --print-cyclonedds need --manifest\n";
      return bus::kExitUsage;
    }
    for (const std::string& name : o.services.empty() ? AllServices() : o.services) {
      ChildSpec spec;
      spec.name = name;
      spec.argv = {bin + "/" + name, "--domain", std::to_string(domain)};
      if (name == "h2r-recorder") spec.argv.insert(spec.argv.end(), {"--out", o.out_dir});
      specs.push_back(std::move(spec));
    }
  }
  if (o.lockstep) {
    for (ChildSpec& s : specs) {
      const std::string service = std::filesystem::path(s.argv[0]).filename().string();
      if (LockstepService(service) &&
          std::find(s.argv.begin(), s.argv.end(), "--lockstep") == s.argv.end()) {
        s.argv.push_back("--lockstep");
      }
    }
  }
  if (o.camera_rate_hz > 0) {
    for (ChildSpec& s : specs) {
      const std::string service = std::filesystem::path(s.argv[0]).filename().string();
      if ((service == "h2r-simulator" || service == "h2r-renderer" ||
           service == "h2r-attention-fusion") &&
          std::find(s.argv.begin(), s.argv.end(), "--camera-rate") == s.argv.end()) {
        s.argv.insert(s.argv.end(), {"--camera-rate", FormatRate(o.camera_rate_hz)});
      }
    }
  }
  // An explicit CYCLONEDDS_URI in our environment wins over the loopback default only; a
  // manifest's own choice (unicast or a file) wins over the environment.
  if (std::getenv("CYCLONEDDS_URI") && cyclone_xml.empty() &&
      (o.manifest.empty() || cyclone_uri == "file://" + LoopbackXmlPath())) {
    uri_from_env = true;
  }
  if (!uri_from_env) setenv("CYCLONEDDS_URI", cyclone_uri.c_str(), 1);
  SecureEnv secure;
  std::vector<std::string> programs;
  for (const ChildSpec& s : specs) programs.push_back(s.argv[0]);
  if (!secure.Prepare(security, domain, std::getenv("CYCLONEDDS_URI"), programs, "", &error)) {
    std::cerr << "h2r launch: " << error << "\n";
    cleanup();
    return bus::kExitUsage;
  }
  for (ChildSpec& s : specs) s.env = secure.ChildEnv(s.argv[0]);

  if (o.dry_run) {
    std::cout << "CYCLONEDDS_URI=" << std::getenv("CYCLONEDDS_URI")
              << (cyclone_xml.empty() ? "" : "  (generated at launch; --print-cyclonedds shows it)")
              << (security.enabled() ? "  + each service's identity of " + security.pki_dir +
                                           " (" + security.protection + ")"
                                     : std::string())
              << "\n";
    for (const ChildSpec& s : specs) {
      for (size_t i = 0; i < s.argv.size(); ++i) std::cout << (i ? " " : "") << s.argv[i];
      std::cout << "\n";
    }
    cleanup();
    return bus::kExitOk;
  }

  Supervisor supervisor;
  for (ChildSpec& spec : specs) {
    if (!o.log_dir.empty()) spec.log_path = o.log_dir + "/" + spec.name + ".log";
    if (!supervisor.Start(spec, &error)) {
      std::cerr << "h2r launch: " << error << "\n";
      supervisor.StopAll();
      cleanup();
      return bus::kExitFailure;
    }
    std::cerr << "h2r launch: started " << spec.name << "\n";
  }
  bool died = false;
  while (!shutdown.requested() && supervisor.running() > 0) {
    for (const ChildExit& e : supervisor.Reap()) {
      std::cerr << "h2r launch: " << e.Describe() << "\n";
      died = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (const ChildExit& e : supervisor.StopAll()) {
    std::cerr << "h2r launch: stopped " << e.Describe() << "\n";
  }
  cleanup();
  return died && !shutdown.requested() ? bus::kExitFailure : bus::kExitOk;
}

}  // namespace h2r::front
