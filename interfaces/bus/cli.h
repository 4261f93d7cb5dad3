// Command-line and configuration-file helpers shared by every binary's edge.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

namespace h2r::bus {

// Exit codes of every command: 0 success, 1 other failure, 2 bad usage or bad input.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Parses argv into `app`. Returns an exit code when the program should stop now (--help
// printed: 0; bad usage reported on stderr: 2), nullopt to go on.
std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv);

// A YAML configuration file of flat `key: value` pairs. Every key read is remembered, so
// that Finish() can refuse keys nobody knows (typos must not pass silently).
class ConfigFile final {
 public:
  // An empty path gives an empty configuration (all defaults).
  static std::optional<ConfigFile> Load(const std::string& path, std::string* error);

  // Reads `key` into *value when present. Returns false with the error when present but of
  // the wrong type.
  template <typename T>
  bool Get(const std::string& key, T* value, std::string* error) {
    known_.insert(key);
    if (!root_ || !root_[key]) return true;
    try {
      *value = root_[key].as<T>();
      return true;
    } catch (const YAML::Exception& e) {
      *error = path_ + ": key '" + key + "' (line " + std::to_string(root_[key].Mark().line + 1) +
               "): " + e.what();
      return false;
    }
  }
  // False with the first unknown key in *error.
  bool Finish(std::string* error) const;

 private:
  std::string path_;
  YAML::Node root_;
  std::set<std::string> known_;
};

}  // namespace h2r::bus
