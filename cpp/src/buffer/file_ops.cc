#include "file_ops.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <random>

#include "rarbot/buffer.h"
#include "rarbot/buffer_schema.h"

namespace rarbot::fileops {

using Kind = BufferError::Kind;
namespace fs = std::filesystem;

namespace {
[[noreturn]] void ThrowErrno(const fs::path& path, const std::string& op,
                             const std::string& expected) {
  throw BufferError(Kind::kIo, path.string(), op, expected, std::strerror(errno));
}

class Fd {
 public:
  Fd(const fs::path& path, int flags, mode_t mode = 0644)
      : fd_(::open(path.c_str(), flags | O_CLOEXEC, mode)) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};
}  // namespace

void FsyncPath(const fs::path& path) {
  std::error_code ec;
  const bool dir = fs::is_directory(path, ec);
  Fd fd(path, O_RDONLY | (dir ? O_DIRECTORY : 0));
  if (fd.get() < 0) ThrowErrno(path, "open", "a path to fsync");
  if (::fsync(fd.get()) != 0) ThrowErrno(path, "fsync", "durable data");
}

fs::path TempPathFor(const fs::path& final) {
  static thread_local std::mt19937_64 gen(std::random_device{}());
  char suffix[16];
  std::snprintf(suffix, sizeof(suffix), "%08x", static_cast<unsigned>(gen()));
  return final.parent_path() / (std::string(schema::kBufferTmpPrefix) + std::to_string(::getpid()) +
                                "-" + suffix + "-" + final.filename().string());
}

void CommitReplace(const fs::path& tmp, const fs::path& final) {
  FsyncPath(tmp);
  if (::rename(tmp.c_str(), final.c_str()) != 0)
    ThrowErrno(final, "rename", "an atomic replace of " + tmp.string());
  FsyncPath(final.parent_path().empty() ? fs::path(".") : final.parent_path());
}

void WriteFileAtomic(const fs::path& final, const std::string& data) {
  const fs::path tmp = TempPathFor(final);
  TempFileGuard guard(tmp);
  {
    Fd fd(tmp, O_WRONLY | O_CREAT | O_EXCL);
    if (fd.get() < 0) ThrowErrno(tmp, "open", "a new temporary file");
    size_t done = 0;
    while (done < data.size()) {
      ssize_t n = ::write(fd.get(), data.data() + done, data.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) ThrowErrno(tmp, "write", "all bytes written");
      done += static_cast<size_t>(n);
    }
  }
  CommitReplace(tmp, final);
  guard.Release();
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowErrno(path, "open", "a readable file");
  std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) ThrowErrno(path, "read", "a readable file");
  return out;
}

std::string Sha256File(const fs::path& path) {
  Fd fd(path, O_RDONLY);
  if (fd.get() < 0) ThrowErrno(path, "open", "a readable file to hash");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
    throw BufferError(Kind::kIo, path.string(), "sha256", "an OpenSSL digest context", "failure");
  std::vector<unsigned char> block(1 << 20);
  for (;;) {
    ssize_t n = ::read(fd.get(), block.data(), block.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) ThrowErrno(path, "read", "a readable file to hash");
    if (n == 0) break;
    EVP_DigestUpdate(ctx.get(), block.data(), static_cast<size_t>(n));
  }
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx.get(), md.data(), &len);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned i = 0; i < len; ++i) {
    hex += kHex[md[i] >> 4];
    hex += kHex[md[i] & 15];
  }
  return hex;
}

TempFileGuard::~TempFileGuard() {
  if (!path_.empty()) ::unlink(path_.c_str());
}

FileLock::FileLock(const fs::path& lock_file) {
  fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) ThrowErrno(lock_file, "lock", "a lock file that can be opened");
  while (::flock(fd_, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    int saved = errno;
    ::close(fd_);
    errno = saved;
    ThrowErrno(lock_file, "lock", "an exclusive flock");
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace rarbot::fileops
