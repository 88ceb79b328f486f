#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "buffer_fixtures.h"
#include "rarbot/buffer.h"
#include "test_support.h"

namespace rarbot {
namespace {

using Kind = BufferError::Kind;
using testing::RandomDemonstration;
namespace fs = std::filesystem;

TEST(MemoryBuffer, CreateAppendOpenLoad) {
  testing::TempDir dir;
  const fs::path root = dir.path() / "buf";
  MemoryBuffer b = MemoryBuffer::Create(root);
  EXPECT_EQ(b.size(), 0u);
  EXPECT_EQ(b.Append(RandomDemonstration(0)), "demo_00000");
  EXPECT_EQ(b.Append(RandomDemonstration(1), WriteOptions{3}), "demo_00001");
  EXPECT_EQ(b.Names(), (std::vector<std::string>{"demo_00000", "demo_00001"}));
  MemoryBuffer o = MemoryBuffer::Open(root, OpenOptions{false, true});
  ASSERT_EQ(o.size(), 2u);
  EXPECT_EQ(o.Entries()[1].object_id, "mug_1");
  EXPECT_EQ(o.Entries()[1].num_observations, 4);
  EXPECT_EQ(o.Entries()[1].sha256.size(), 64u);
  testing::ExpectSameDemo(RandomDemonstration(1), o.Load("demo_00001"));
  EXPECT_TRUE(o.Load("demo_00000", false).obs_rgb.empty());
  EXPECT_TRUE(o.Ignored().empty());
  EXPECT_THROW(o.Load("demo_00009"), BufferError);
  EXPECT_NO_THROW(MemoryBuffer::Create(dir.path() / "empty"));
  EXPECT_NO_THROW(MemoryBuffer::Create(dir.path() / "empty"));  // an empty buffer is fine
}

TEST(MemoryBuffer, CreateRefusesDataAndOpenRefusesNonBuffers) {
  testing::TempDir dir;
  std::ofstream(dir.path() / "notes.txt") << "mine";
  EXPECT_THROW(MemoryBuffer::Create(dir.path()), BufferError);
  EXPECT_TRUE(fs::exists(dir.path() / "notes.txt"));
  try {
    MemoryBuffer::Open(dir.path());
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kNotFound);
    EXPECT_NE(e.file().find("manifest.json"), std::string::npos);
  }
  MemoryBuffer b = MemoryBuffer::Create(dir.path() / "b");
  b.Append(RandomDemonstration(0));
  EXPECT_THROW(MemoryBuffer::Create(dir.path() / "b"), BufferError);
  EXPECT_THROW(MemoryBuffer::Open(dir.path() / "absent"), BufferError);
}

TEST(MemoryBuffer, InvalidAppendWritesNothing) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  Demonstration d = RandomDemonstration(0);
  d.obs_label[0].x = std::nan("");
  EXPECT_THROW(b.Append(d), BufferError);
  EXPECT_EQ(MemoryBuffer::Open(dir.path()).size(), 0u);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) files += e.path().extension() == ".h5";
  EXPECT_EQ(files, 0);
}

TEST(MemoryBuffer, SkipInvalidAndIgnoredFiles) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  for (unsigned i = 0; i < 3; ++i) b.Append(RandomDemonstration(i));
  fs::resize_file(dir.path() / "demo_00001.h5", 100);              // corrupt one listed file
  std::ofstream(dir.path() / ".tmp-1-x-demo_00003.h5") << "half";  // a killed writer's leftover
  try {
    MemoryBuffer::Open(dir.path());
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_NE(e.file().find("demo_00001.h5"), std::string::npos);
  }
  MemoryBuffer o = MemoryBuffer::Open(dir.path(), OpenOptions{true, false});
  EXPECT_EQ(o.Names(), (std::vector<std::string>{"demo_00000", "demo_00002"}));
  ASSERT_EQ(o.Invalid().size(), 1u);
  EXPECT_EQ(o.Invalid()[0].file, "demo_00001.h5");
  EXPECT_EQ(o.Ignored(), (std::vector<std::string>{".tmp-1-x-demo_00003.h5"}));
  fs::remove(dir.path() / "demo_00002.h5");  // a missing listed file
  MemoryBuffer m = MemoryBuffer::Open(dir.path(), OpenOptions{true, false});
  EXPECT_EQ(m.Names(), (std::vector<std::string>{"demo_00000"}));
  EXPECT_EQ(m.Invalid().size(), 2u);
}

TEST(MemoryBuffer, ChecksumVerification) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  b.Append(RandomDemonstration(0));
  {  // flip one pixel byte with the header intact
    std::fstream f(dir.path() / "demo_00000.h5", std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(-2000, std::ios::end);
    char c;
    f.get(c);
    f.seekp(-2000, std::ios::end);
    f.put(static_cast<char>(c ^ 1));
  }
  EXPECT_NO_THROW(MemoryBuffer::Open(dir.path()));
  try {
    MemoryBuffer::Open(dir.path(), OpenOptions{false, true});
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "sha256");
  }
}

TEST(MemoryBuffer, OrphanFileIsNotOverwritten) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  b.Append(RandomDemonstration(0));
  std::ofstream(dir.path() / "demo_00001.h5") << "renamed before the manifest was written";
  MemoryBuffer o = MemoryBuffer::Open(dir.path());
  EXPECT_EQ(o.Ignored(), (std::vector<std::string>{"demo_00001.h5"}));
  EXPECT_EQ(o.Append(RandomDemonstration(2)), "demo_00002");
}

TEST(MemoryBuffer, FeaturesMergeAndErrors) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  for (unsigned i = 0; i < 3; ++i) b.Append(RandomDemonstration(i, 8, 8, 2 + static_cast<int>(i)));
  const std::string hash = "0123456789abcdef";
  auto feats = [](const std::string& name, int rows, float base) {
    FeatureSet s;
    std::vector<float> obs(static_cast<size_t>(rows) * 3);
    for (size_t k = 0; k < obs.size(); ++k) obs[k] = base + static_cast<float>(k);
    s.Add(name, obs, {base, base, base});
    return s;
  };
  b.WriteFeatures("dino", hash, feats("demo_00002", 4, 20));
  b.WriteFeatures("dino", hash, feats("demo_00000", 2, 0));  // merged, not replaced
  b.WriteFeatures("clip", "fedcba9876543210", feats("demo_00001", 3, 10));
  EXPECT_EQ(b.FeatureKeys(), (std::vector<std::string>{"clip@fedcba987654", "dino@0123456789ab"}));
  FeatureSet r = MemoryBuffer::Open(dir.path()).ReadFeatures("dino", hash);
  EXPECT_EQ(r.demo_names, (std::vector<std::string>{"demo_00000", "demo_00002"}));  // buffer order
  EXPECT_EQ(r.rows(), 6u);
  EXPECT_EQ(r.row_demo, (std::vector<std::int32_t>{0, 0, 1, 1, 1, 1}));
  EXPECT_EQ(r.obs[3 * 2], 20.0f);
  EXPECT_EQ(r.bottleneck, (std::vector<float>{0, 0, 0, 20, 20, 20}));
  EXPECT_THROW(b.WriteFeatures("dino", hash, feats("demo_00001", 2, 0)),
               BufferError);  // 3 observations
  EXPECT_THROW(b.WriteFeatures("dino", hash, feats("demo_00009", 2, 0)),
               BufferError);  // unknown demo
  try {
    b.ReadFeatures("siglip", hash);
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kNotFound);
    EXPECT_NE(e.expected().find("clip@fedcba987654, dino@0123456789ab"), std::string::npos)
        << e.what();
    EXPECT_NE(e.got().find("siglip@0123456789ab"), std::string::npos);
  }
  // Same 12-character prefix, different full hash: refused, never mixed.
  EXPECT_THROW(b.ReadFeatures("dino", "0123456789abXXXX"), BufferError);
}

// Frame features (VINN's memory): their own file and keys, one row per trajectory step of a demo
// recorded with frames, tagged with demo and step; refused for a demo without frames; dropped
// with the demo when it is replaced.
TEST(MemoryBuffer, FrameFeaturesRowsKeysAndErrors) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  for (unsigned i = 0; i < 3; ++i) {
    Demonstration d = RandomDemonstration(i, 8, 8, 2, 3 + static_cast<int>(i));
    if (i != 1) testing::AddRandomFrames(d, i);  // demo_00001 recorded without frames
    b.Append(d);
  }
  const std::string hash = "0123456789abcdef";
  auto frames = [](const std::string& name, int steps, float base) {
    FrameFeatureSet s;
    std::vector<float> v(static_cast<size_t>(steps) * 2);
    for (size_t k = 0; k < v.size(); ++k) v[k] = base + static_cast<float>(k);
    s.Add(name, v, 2);
    return s;
  };
  b.WriteFrameFeatures("dino", hash, frames("demo_00002", 5, 100));
  b.WriteFrameFeatures("dino", hash, frames("demo_00000", 3, 0));  // merged
  EXPECT_EQ(b.FrameFeatureKeys(), (std::vector<std::string>{"dino@0123456789ab"}));
  EXPECT_TRUE(b.FeatureKeys().empty());  // the observation features' keys are not these
  FrameFeatureSet r = MemoryBuffer::Open(dir.path()).ReadFrameFeatures("dino", hash);
  EXPECT_EQ(r.demo_names, (std::vector<std::string>{"demo_00000", "demo_00002"}));
  EXPECT_EQ(r.rows(), 8u);
  EXPECT_EQ(r.row_demo, (std::vector<std::int32_t>{0, 0, 0, 1, 1, 1, 1, 1}));
  EXPECT_EQ(r.row_step, (std::vector<std::int32_t>{0, 1, 2, 0, 1, 2, 3, 4}));
  EXPECT_EQ(r.frames[2 * 3], 100.0f);
  try {
    b.WriteFrameFeatures("dino", hash, frames("demo_00001", 4, 0));
    FAIL() << "frame features of a demo without frames";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "trajectory/rgb");
    EXPECT_NE(e.file().find("demo_00001.h5"), std::string::npos) << e.what();
  }
  try {
    b.WriteFrameFeatures("dino", hash, frames("demo_00000", 4, 0));  // T = 3
    FAIL() << "a row count other than T";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kShape);
    EXPECT_EQ(e.expected(), "3 rows (one per trajectory step)");
  }
  try {
    b.ReadFrameFeatures("clip", hash);
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kNotFound);
    EXPECT_NE(e.expected().find("dino@0123456789ab"), std::string::npos) << e.what();
  }
  Demonstration replacement = RandomDemonstration(9, 8, 8, 2, 4);
  b.Replace("demo_00000", replacement);
  EXPECT_EQ(b.ReadFrameFeatures("dino", hash).demo_names, (std::vector<std::string>{"demo_00002"}));
}

// The approach's frame features: an `approach` dataset beside `frames`, read back as rows tagged
// row_approach ahead of the trajectory's; A rows exactly, and only for a demo with an approach.
TEST(MemoryBuffer, FrameFeaturesOfTheApproach) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  for (unsigned i = 0; i < 2; ++i) {
    Demonstration d = RandomDemonstration(i, 8, 8, 2, 3);
    testing::AddRandomFrames(d, i);
    if (i == 0) testing::AddRandomApproach(d, 2, i);  // demo_00001: frames, no approach
    b.Append(d);
  }
  const std::string hash = "0123456789abcdef";
  auto set = [](const std::string& name, int approach_rows) {
    FrameFeatureSet s;
    s.Add(name, std::vector<float>(3 * 2, 1.0f), 2,
          std::vector<float>(static_cast<size_t>(approach_rows) * 2, 7.0f));
    return s;
  };
  b.WriteFrameFeatures("dino", hash, set("demo_00000", 2));
  b.WriteFrameFeatures("dino", hash, set("demo_00001", 0));
  const FrameFeatureSet r = MemoryBuffer::Open(dir.path()).ReadFrameFeatures("dino", hash);
  EXPECT_EQ(r.rows(), 8u);
  EXPECT_EQ(r.row_demo, (std::vector<std::int32_t>{0, 0, 0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(r.row_step, (std::vector<std::int32_t>{0, 1, 0, 1, 2, 0, 1, 2}));
  EXPECT_EQ(r.row_approach, (std::vector<std::uint8_t>{1, 1, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(r.frames[0], 7.0f);
  EXPECT_EQ(r.frames[2 * 2], 1.0f);
  try {
    b.WriteFrameFeatures("dino", hash, set("demo_00000", 3));  // A = 2
    FAIL() << "an approach row count other than A";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "demo_00000/approach");
    EXPECT_EQ(e.expected(), "2 rows (one per approach step)");
  }
  try {
    b.WriteFrameFeatures("dino", hash, set("demo_00001", 1));
    FAIL() << "approach features of a demo without an approach";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "approach/rgb");
    EXPECT_NE(e.file().find("demo_00001.h5"), std::string::npos) << e.what();
  }
}

// A taught demonstration replaced by the collected one: the same place in the manifest, a new
// file and name, the old file and its stale features gone, other demos untouched.
TEST(MemoryBuffer, ReplaceKeepsPlaceDropsOldFileAndFeatures) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  for (unsigned i = 0; i < 3; ++i) b.Append(RandomDemonstration(i, 8, 8, 2));
  FeatureSet f;
  f.Add("demo_00001", std::vector<float>(2 * 3, 1.0f), {1, 1, 1});
  f.Add("demo_00002", std::vector<float>(2 * 3, 2.0f), {2, 2, 2});
  b.WriteFeatures("dino", "0123456789abcdef", f);
  const Demonstration replacement = RandomDemonstration(7, 8, 8, 5);
  const std::string name = b.Replace("demo_00001", replacement);
  EXPECT_EQ(name, "demo_00003");
  EXPECT_EQ(b.Names(), (std::vector<std::string>{"demo_00000", "demo_00003", "demo_00002"}));
  EXPECT_FALSE(fs::exists(dir.path() / "demo_00001.h5"));
  MemoryBuffer o = MemoryBuffer::Open(dir.path(), OpenOptions{false, true});
  EXPECT_EQ(o.Names(), b.Names());
  EXPECT_TRUE(o.Ignored().empty());
  EXPECT_EQ(o.Entry("demo_00003").num_observations, 5);
  testing::ExpectSameDemo(replacement, o.Load("demo_00003"));
  testing::ExpectSameDemo(RandomDemonstration(2, 8, 8, 2), o.Load("demo_00002"));
  const FeatureSet r = o.ReadFeatures("dino", "0123456789abcdef");
  EXPECT_EQ(r.demo_names, (std::vector<std::string>{"demo_00002"}));  // the stale rows are gone
  try {
    b.Replace("demo_00009", replacement);
    FAIL() << "replacing an unknown demo must throw";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kNotFound);
    EXPECT_NE(std::string(e.what()).find("demo_00009"), std::string::npos) << e.what();
  }
  Demonstration bad = replacement;
  bad.traj_gripper[0] = 2.0;  // out of [0, 1]: refused before anything is written
  EXPECT_THROW(b.Replace("demo_00000", bad), BufferError);
  EXPECT_EQ(MemoryBuffer::Open(dir.path()).Names(), b.Names());
}

// The staging directory of a collection in progress is the buffer's own, not an ignored file.
TEST(MemoryBuffer, StagingDirectoryIsNotReportedAsIgnored) {
  testing::TempDir dir;
  MemoryBuffer b = MemoryBuffer::Create(dir.path());
  b.Append(RandomDemonstration(0, 8, 8, 2));
  fs::create_directories(dir.path() / "staging" / "mug");
  EXPECT_TRUE(MemoryBuffer::Open(dir.path()).Ignored().empty());
}

TEST(MemoryBuffer, ConcurrentAppendersGetDistinctNames) {
  testing::TempDir dir;
  MemoryBuffer::Create(dir.path());
  constexpr int kProcs = 3, kEach = 4;
  std::vector<pid_t> kids;
  for (int p = 0; p < kProcs; ++p) {
    pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      try {
        MemoryBuffer b = MemoryBuffer::Open(dir.path());
        for (int i = 0; i < kEach; ++i)
          b.Append(RandomDemonstration(static_cast<unsigned>(100 * p + i), 8, 8, 2));
      } catch (...) {
        _exit(1);
      }
      _exit(0);
    }
    kids.push_back(pid);
  }
  for (pid_t pid : kids) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  MemoryBuffer o = MemoryBuffer::Open(dir.path(), OpenOptions{false, true});
  EXPECT_EQ(o.size(), static_cast<size_t>(kProcs * kEach));
  EXPECT_TRUE(o.Ignored().empty());
}

TEST(MemoryBuffer, KillMidAppendKeepsEarlierDemos) {
  testing::TempDir dir;
  MemoryBuffer::Create(dir.path());
  std::mt19937 gen(7);
  for (int trial = 0; trial < 4; ++trial) {
    pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      MemoryBuffer b = MemoryBuffer::Open(dir.path(), OpenOptions{true, false});
      for (unsigned i = 0;; ++i)
        b.Append(RandomDemonstration(1000u * static_cast<unsigned>(trial) + i, 64, 64, 16));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + gen() % 200));
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    MemoryBuffer o =
        MemoryBuffer::Open(dir.path(), OpenOptions{false, true});  // all listed demos intact
    for (const DemoEntry& e : o.Entries()) {  // byte-identical to what was appended
      const unsigned seed = static_cast<unsigned>(std::stoul(e.object_id.substr(4)));
      testing::ExpectSameDemo(RandomDemonstration(seed, 64, 64, 16), o.Load(e.name));
    }
    for (const std::string& f : o.Ignored())
      EXPECT_TRUE(f.starts_with(".tmp-") || f.starts_with("demo_")) << f;
  }
  EXPECT_GT(MemoryBuffer::Open(dir.path()).size(),
            0u);  // the kills did not all come before any append
}

}  // namespace
}  // namespace rarbot
