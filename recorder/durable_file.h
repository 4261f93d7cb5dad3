// Files that are either complete under their final name or absent: written under a temporary
// name in the same directory, synced, then renamed (and the directory synced), so a full disk,
// a crash or a kill never leaves an empty or half-written file where a reader expects a whole
// one. Used for every output of `h2r study` and `h2r recover` and for the recorder's files.
#pragma once

#include <functional>
#include <string>

namespace h2r::durable {

// The temporary name used for `path`: "<path>.part" (one writer per final name).
std::string TempPathFor(const std::string& path);

// fsync(2) of the file at `path` (its data and size on disk). False with *error.
bool SyncFile(const std::string& path, std::string* error);

// Makes `temp` the file `path`: syncs `temp`, renames it over `path`, syncs the directory.
// On failure `temp` is removed, `path` is left as it was, and *error says what failed.
bool Commit(const std::string& temp, const std::string& path, std::string* error);

// Writes `content` to `path` durably (TempPathFor, write, Commit). False with *error ("report.json:
// No space left on device") and `path` untouched when any step fails.
bool WriteFile(const std::string& path, const std::string& content, std::string* error);

// Runs `write(temp)` (which writes a whole file at `temp` and returns false with *error on
// failure) with temp "<stem>.part<ext>" (the extension kept, as encoders choose the format by
// it), then Commit()s it to `path`. For writers that take a path (PNG encoders).
bool WriteVia(const std::string& path,
              const std::function<bool(const std::string& temp, std::string* error)>& write,
              std::string* error);

}  // namespace h2r::durable
