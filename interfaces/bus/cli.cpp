#include "bus/cli.h"

#include <iostream>

namespace h2r::bus {

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n"
              << "Run with --help for usage.\n";
    return kExitUsage;
  }
  return std::nullopt;
}

std::optional<ConfigFile> ConfigFile::Load(const std::string& path, std::string* error) {
  ConfigFile c;
  c.path_ = path;
  if (path.empty()) return c;
  try {
    c.root_ = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    *error = path + ": " + e.what();
    return std::nullopt;
  }
  if (c.root_ && !c.root_.IsNull() && !c.root_.IsMap()) {
    *error = path + ": expected a map of key: value pairs";
    return std::nullopt;
  }
  return c;
}

bool ConfigFile::Finish(std::string* error) const {
  if (!root_ || !root_.IsMap()) return true;
  for (const auto& kv : root_) {
    const std::string key = kv.first.as<std::string>();
    if (!known_.contains(key)) {
      std::string keys;
      for (const auto& k : known_) keys += (keys.empty() ? "" : ", ") + k;
      *error = path_ + ": unknown key '" + key + "' (line " +
               std::to_string(kv.first.Mark().line + 1) + "); known keys: " + keys;
      return false;
    }
  }
  return true;
}

}  // namespace h2r::bus
