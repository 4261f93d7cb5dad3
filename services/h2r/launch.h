// `h2r launch`: services as supervised child processes, from flags or from a launch manifest.
//
// A launch manifest (YAML, see deploy/manifests/ and the README's "Across machines") names the
// host groups of a deployment, the services each group runs with their arguments and
// configuration, and how DDS discovers peers:
//
//   domain: 0                      # optional; `h2r launch --domain` overrides it
//   cyclonedds: unicast            # loopback (default) | unicast | a Cyclone XML file
//   hosts:                         # host group -> its address (unicast: the peer list)
//     sim:   {address: 10.99.0.1}
//     model: {address: 10.99.0.2}
//   services:
//     - service: simulator         # h2r-simulator ("h2r-" may be left out)
//       host: sim
//       args: [--id, sim-a]        # optional, passed after --domain D
//       config: {max_concurrent_episodes: 2}   # optional: a map (written to a file) or a path
//   security: {pki: /etc/h2r/pki, protection: encrypted}   # optional: DDS Security, every
//                                  # service under its identity (docs/security.md); the PKI
//                                  # path is relative to the manifest; protection defaults
//                                  # to authenticated
//
// `h2r launch --manifest FILE --host sim` starts the services of group "sim". With
// `cyclonedds: unicast` it writes a Cyclone configuration for that group (its own address as
// the interface, every group's address as a peer, multicast off, ParticipantIndex auto) from
// deploy/cyclonedds/multi-host.xml and hands it to the children through CYCLONEDDS_URI.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bus/security.h"

namespace h2r::front {

// One service entry of a manifest.
struct ManifestService {
  std::string service;             // "h2r-simulator"
  std::string host;                // host group
  std::vector<std::string> args;   // extra arguments
  std::string config_yaml;         // inline configuration, as YAML text ("" : none)
  std::string config_path;         // configuration file (absolute) ("" : none)
  int line = 0;                    // 1-based line of the entry in the manifest
};

struct Manifest {
  std::string path;
  uint32_t domain = 0;
  std::string cyclonedds = "loopback";  // "loopback", "unicast" or an absolute XML path
  std::vector<std::pair<std::string, std::string>> hosts;  // group -> address, in file order
  std::vector<ManifestService> services;
  bus::Security security;  // `security:` (pki_dir "" : none)
};

// Reads and checks a manifest. False with *error ("FILE:LINE: unknown key 'hsot'") when the
// file cannot be read, is not YAML, has an unknown key, names an unknown service, or a service
// names a host group the manifest does not define.
bool LoadManifest(const std::string& path, Manifest* manifest, std::string* error);

// The Cyclone DDS configuration text for host group `group` of a unicast manifest: the
// multi-host template (deploy/cyclonedds/multi-host.xml) with the group's address as the
// interface and every group's address as a peer. False with *error for an unknown group.
bool UnicastCycloneXml(const Manifest& manifest, const std::string& group, std::string* xml,
                       std::string* error);

struct LaunchOptions {
  std::vector<std::string> services;  // empty: all eight (with a manifest: all of the group)
  uint32_t domain = 0;
  bool domain_given = false;           // --domain on the command line (overrides the manifest)
  std::string out_dir = "recordings";  // the recorder's --out unless its args name one
  std::string log_dir;                 // "" : children inherit our stdout/stderr
  std::string manifest;                // --manifest FILE
  std::string host;                    // --host GROUP (required with a manifest)
  bool print_cyclonedds = false;       // print the group's CYCLONEDDS_URI and exit
  bool dry_run = false;                // print the command lines and exit
  bool lockstep = false;               // --lockstep to the services that take it (study.h)
  // --camera-rate HZ to the simulator, the renderer and the fusion (0: none; with --lockstep,
  // kLockstepCameraRateHz unless --camera-rate says otherwise, as `h2r study` does).
  double camera_rate_hz = 0;
  bus::Security security;              // --secure DIR / --protection (over the manifest's)
};

// Starts the services and supervises them until SIGINT/SIGTERM or until every one has
// ended; a child that dies is reported with its name and exit status. Returns the exit code:
// 0 after a signal with every child stopped, 1 when children died on their own, 2 on bad
// usage or a bad manifest.
int RunLaunch(const LaunchOptions& options);

}  // namespace h2r::front
