// Crash-safe file replacement, file hashing and the appenders' lock, shared by the demo files,
// the manifest and the feature files. The Python side (rarbot/buffer/atomic.py) does the same.
#pragma once

#include <filesystem>
#include <string>

namespace rarbot::fileops {

// fsync of a file or directory; throws BufferError(kIo) naming the path.
void FsyncPath(const std::filesystem::path& path);

// A unique temporary name beside `final` (".tmp-<pid>-<random>-<name>"), ignored by readers.
std::filesystem::path TempPathFor(const std::filesystem::path& final);

// fsync(tmp), rename(tmp, final), fsync(dir): after it returns `final` is durable; if the
// process dies before, `final` is untouched (old content or absent).
void CommitReplace(const std::filesystem::path& tmp, const std::filesystem::path& final);

// Writes `data` to a temporary file and commits it over `final`.
void WriteFileAtomic(const std::filesystem::path& final, const std::string& data);

std::string ReadFile(const std::filesystem::path& path);

// Lowercase hex SHA-256 of the file's bytes (OpenSSL).
std::string Sha256File(const std::filesystem::path& path);

// Removes the temporary file unless Release() was called (a write that threw leaves nothing).
class TempFileGuard {
 public:
  explicit TempFileGuard(std::filesystem::path path) : path_(std::move(path)) {}
  ~TempFileGuard();
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;
  void Release() { path_.clear(); }

 private:
  std::filesystem::path path_;
};

// Exclusive flock on a lock file for the object's lifetime (shared with Python's fcntl.flock).
class FileLock {
 public:
  explicit FileLock(const std::filesystem::path& lock_file);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace rarbot::fileops
