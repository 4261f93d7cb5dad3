#include "durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace h2r::durable {
namespace {

std::string Errno(const std::string& what, const std::string& path) {
  return path + ": " + what + ": " + std::strerror(errno);
}

bool SyncDirectoryOf(const std::string& path, std::string* error) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    *error = Errno("cannot open the directory to sync it", dir);
    return false;
  }
  const bool ok = ::fsync(fd) == 0;
  if (!ok) *error = Errno("cannot sync the directory", dir);
  ::close(fd);
  return ok;
}

}  // namespace

std::string TempPathFor(const std::string& path) { return path + ".part"; }

bool SyncFile(const std::string& path, std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = Errno("cannot open to sync", path);
    return false;
  }
  const bool ok = ::fsync(fd) == 0;
  if (!ok) *error = Errno("cannot sync", path);
  ::close(fd);
  return ok;
}

bool Commit(const std::string& temp, const std::string& path, std::string* error) {
  if (!SyncFile(temp, error)) {
    std::remove(temp.c_str());
    return false;
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    *error = Errno("cannot rename " + temp + " to it", path);
    std::remove(temp.c_str());
    return false;
  }
  return SyncDirectoryOf(path, error);
}

bool WriteFile(const std::string& path, const std::string& content, std::string* error) {
  const std::string temp = TempPathFor(path);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    *error = Errno("cannot create", temp);
    return false;
  }
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      *error = Errno("cannot write", path);
      ::close(fd);
      std::remove(temp.c_str());
      return false;
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    *error = Errno("cannot sync", path);
    ::close(fd);
    std::remove(temp.c_str());
    return false;
  }
  if (::close(fd) != 0) {
    *error = Errno("cannot close", path);
    std::remove(temp.c_str());
    return false;
  }
  return Commit(temp, path, error);
}

bool WriteVia(const std::string& path,
              const std::function<bool(const std::string& temp, std::string* error)>& write,
              std::string* error) {
  // The extension stays last: encoders pick the format by it ("trust_curves.part.png").
  const std::filesystem::path p(path);
  const std::string temp =
      (p.parent_path() / (p.stem().string() + ".part" + p.extension().string())).string();
  if (!write(temp, error)) {
    std::remove(temp.c_str());
    return false;
  }
  return Commit(temp, path, error);
}

}  // namespace h2r::durable
