#include "../../../cpp/src/buffer/file_ops.h"  // private header of the buffer component

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "rarbot/buffer.h"
#include "test_support.h"

namespace rarbot::fileops {
namespace {

namespace fs = std::filesystem;

TEST(FileOps, Sha256KnownVectors) {
  testing::TempDir dir;
  std::ofstream(dir.path() / "abc") << "abc";
  EXPECT_EQ(Sha256File(dir.path() / "abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  std::ofstream(dir.path() / "empty").close();
  EXPECT_EQ(Sha256File(dir.path() / "empty"),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_THROW(Sha256File(dir.path() / "missing"), BufferError);
}

TEST(FileOps, WriteFileAtomicReplacesAndLeavesNoTemporary) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "manifest.json";
  WriteFileAtomic(p, "first");
  WriteFileAtomic(p, "second, longer");
  EXPECT_EQ(ReadFile(p), "second, longer");
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1);
}

TEST(FileOps, TempPathIsBesideAndRecognisable) {
  const fs::path t = TempPathFor("/some/dir/demo_00001.h5");
  EXPECT_EQ(t.parent_path(), fs::path("/some/dir"));
  EXPECT_TRUE(t.filename().string().starts_with(".tmp-"));
  EXPECT_TRUE(t.filename().string().ends_with("demo_00001.h5"));
  EXPECT_NE(t, TempPathFor("/some/dir/demo_00001.h5"));
}

TEST(FileOps, TempFileGuardRemovesUnlessReleased) {
  testing::TempDir dir;
  const fs::path a = dir.path() / "a", b = dir.path() / "b";
  std::ofstream(a) << "x";
  std::ofstream(b) << "x";
  { TempFileGuard g(a); }
  {
    TempFileGuard g(b);
    g.Release();
  }
  EXPECT_FALSE(fs::exists(a));
  EXPECT_TRUE(fs::exists(b));
}

TEST(FileOps, CommitReplaceFailureIsAnIoError) {
  testing::TempDir dir;
  try {
    CommitReplace(dir.path() / "absent", dir.path() / "final");
    FAIL() << "no error";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), BufferError::Kind::kIo);
    EXPECT_NE(e.file().find("absent"), std::string::npos);
  }
}

TEST(FileOps, FileLockExcludesOtherProcesses) {
  testing::TempDir dir;
  const fs::path lock_file = dir.path() / ".lock";
  FileLock lock(lock_file);
  pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // a second process cannot take the lock while we hold it
    int fd = ::open(lock_file.c_str(), O_RDWR);
    _exit(::flock(fd, LOCK_EX | LOCK_NB) == 0 ? 1 : 0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace rarbot::fileops
