#include "../../../cpp/src/buffer/demo_file.h"  // private headers of the buffer component

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "../../../cpp/src/buffer/hdf5_handle.h"
#include "buffer_fixtures.h"
#include "test_support.h"

namespace rarbot::demofile {
namespace {

using Kind = BufferError::Kind;
namespace fs = std::filesystem;

BufferError ReadError(const fs::path& path) {
  try {
    Read(path);
  } catch (const BufferError& e) {
    return e;
  }
  ADD_FAILURE() << "no error reading " << path;
  return BufferError(Kind::kInvalid, "", "", "", "");
}

// Opens a written file read-write with the raw HDF5 API to damage it on purpose.
struct RawFile {
  explicit RawFile(const fs::path& p) : id(H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {}
  ~RawFile() { H5Fclose(id); }
  hid_t id;
};

TEST(DemoFile, RoundTripIsBitExact) {
  testing::TempDir dir;
  for (int gzip : {0, 4}) {
    const fs::path p = dir.path() / ("d" + std::to_string(gzip) + ".h5");
    const Demonstration d = testing::RandomDemonstration(5, 12, 20, 3, 7);
    Write(p, d, WriteOptions{gzip, /*checksum=*/gzip == 0});
    testing::ExpectSameDemo(d, Read(p));
    const Header hd = ReadHeader(p);
    EXPECT_EQ(hd.image_height, 12);
    EXPECT_EQ(hd.image_width, 20);
    EXPECT_EQ(hd.num_observations, 3);
    EXPECT_EQ(hd.num_steps, 7);
    EXPECT_EQ(hd.object_id, d.object_id);
    const Demonstration lazy = Read(p, /*observations=*/false);
    EXPECT_TRUE(lazy.obs_rgb.empty());
    EXPECT_TRUE(lazy.obs_pose.empty());
    testing::ExpectSameDemo(d, lazy, /*observations=*/false);
  }
  EXPECT_THROW(Write(dir.path() / "d0.h5", testing::RandomDemonstration(1)),
               BufferError);  // never overwrites
}

TEST(DemoFile, FramesRoundTripAndAreOptional) {
  testing::TempDir dir;
  Demonstration d = testing::RandomDemonstration(6, 12, 20, 3, 7);
  testing::AddRandomFrames(d, 6);
  ASSERT_EQ(d.traj_rgb.size(), 7u * 12 * 20 * 3);
  for (int gzip : {0, 3}) {
    const fs::path p = dir.path() / ("f" + std::to_string(gzip) + ".h5");
    Write(p, d, WriteOptions{gzip, true});
    EXPECT_TRUE(ReadHeader(p).has_frames);
    const Demonstration back = Read(p);
    EXPECT_TRUE(back.has_frames());
    testing::ExpectSameDemo(d, back);
    // Without the observations the frames stay on disk too (the runtime's replay needs neither).
    EXPECT_FALSE(Read(p, /*observations=*/false).has_frames());
  }
  // A file written without frames (every file before they existed) reads as before.
  const fs::path old = dir.path() / "old.h5";
  Write(old, testing::RandomDemonstration(6, 12, 20, 3, 7));
  EXPECT_FALSE(ReadHeader(old).has_frames);
  EXPECT_FALSE(Read(old).has_frames());
}

TEST(DemoFile, FramesAreCheckedWhenPresent) {
  testing::TempDir dir;
  Demonstration d = testing::RandomDemonstration(7, 8, 8, 2, 5);
  testing::AddRandomFrames(d, 7);
  Demonstration short_rgb = d;
  short_rgb.traj_rgb.resize(4 * 8 * 8 * 3);  // one frame missing
  try {
    short_rgb.Validate("<memory>");
    ADD_FAILURE() << "a missing frame passed";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kShape);
    EXPECT_EQ(e.field(), "trajectory/rgb");
    EXPECT_EQ(e.expected(), "T=5x8x8x3 = 960 elements");
  }
  Demonstration nan_depth = d;
  nan_depth.traj_depth[70] = std::nanf("");
  try {
    nan_depth.Validate("<memory>");
    ADD_FAILURE() << "a NaN frame depth passed";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "trajectory/depth");
    EXPECT_EQ(e.expected(), "finite values");
  }
  // On disk: the depth half of the frames removed, the file is corrupt (both or neither).
  const fs::path p = dir.path() / "half.h5";
  Write(p, d);
  {
    RawFile raw(p);
    H5Ldelete(raw.id, "trajectory/depth", H5P_DEFAULT);
  }
  BufferError e = ReadError(p);
  EXPECT_EQ(e.kind(), Kind::kCorrupt);
  EXPECT_EQ(e.file(), p.string());
  EXPECT_EQ(e.field(), "trajectory/depth");
  EXPECT_EQ(e.got(), "missing");
}

TEST(DemoFile, ApproachRoundTripsAndIsAllOrNone) {
  testing::TempDir dir;
  Demonstration d = testing::RandomDemonstration(5, 8, 10, 3, 4);
  testing::AddRandomFrames(d, 5);
  testing::AddRandomApproach(d, 6, 9);
  const fs::path p = dir.path() / "a.h5";
  Write(p, d, WriteOptions{2, true});
  EXPECT_EQ(ReadHeader(p).num_approach_steps, 6);
  testing::ExpectSameDemo(d, Read(p));
  // Without observations: the approach's twists and gripper, not its frames.
  const Demonstration light = Read(p, /*observations=*/false);
  EXPECT_EQ(light.num_approach_steps(), 6u);
  EXPECT_TRUE(light.approach_rgb.empty());
  EXPECT_EQ(light.approach_gripper, d.approach_gripper);
  // In memory: an approach without the trajectory's frames, a frame short, a bad gripper.
  Demonstration no_frames = d;
  no_frames.traj_rgb.clear();
  no_frames.traj_depth.clear();
  try {
    no_frames.Validate("<memory>");
    ADD_FAILURE() << "an approach without trajectory frames passed";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "trajectory/rgb");
  }
  Demonstration short_depth = d;
  short_depth.approach_depth.resize(5 * 8 * 10);
  try {
    short_depth.Validate("<memory>");
    ADD_FAILURE() << "a missing approach frame passed";
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "approach/depth");
    EXPECT_EQ(e.expected(), "A=6x8x10 = 480 elements");
  }
  Demonstration bad_gripper = d;
  bad_gripper.approach_gripper[2] = 1.5;
  EXPECT_THROW(bad_gripper.Validate("<memory>"), BufferError);
  // On disk: one dataset of the group removed, the file is corrupt, naming it.
  for (const char* key : {"approach/gripper", "approach/rgb"}) {
    const fs::path q = dir.path() / (std::string("half-") + (key + 9) + ".h5");
    Write(q, d);
    {
      RawFile raw(q);
      H5Ldelete(raw.id, key, H5P_DEFAULT);
    }
    BufferError e = ReadError(q);
    EXPECT_EQ(e.kind(), Kind::kCorrupt);
    EXPECT_EQ(e.field(), key);
    EXPECT_EQ(e.got(), "missing");
  }
  // The approach kept and the trajectory's frames removed: corrupt, naming trajectory/rgb.
  const fs::path q = dir.path() / "no-traj-frames.h5";
  Write(q, d);
  {
    RawFile raw(q);
    H5Ldelete(raw.id, "trajectory/rgb", H5P_DEFAULT);
    H5Ldelete(raw.id, "trajectory/depth", H5P_DEFAULT);
  }
  EXPECT_EQ(ReadError(q).field(), "trajectory/rgb");
  // A file with frames and no approach (written before it existed) reads as before.
  Demonstration old = d;
  old.approach_twist.clear();
  old.approach_gripper.clear();
  old.approach_rgb.clear();
  old.approach_depth.clear();
  const fs::path o = dir.path() / "old.h5";
  Write(o, old);
  EXPECT_EQ(ReadHeader(o).num_approach_steps, 0);
  EXPECT_FALSE(Read(o).has_approach());
}

TEST(DemoFile, TruncatedFileIsCorrupt) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "t.h5";
  Write(p, testing::RandomDemonstration(1));
  const auto size = fs::file_size(p);
  for (double frac : {0.0, 0.1, 0.5, 0.9, 0.999}) {
    fs::resize_file(p, static_cast<uintmax_t>(static_cast<double>(size) * frac));
    BufferError e = ReadError(p);
    EXPECT_EQ(e.kind(), Kind::kCorrupt) << frac << ": " << e.what();
    EXPECT_EQ(e.file(), p.string());
  }
}

TEST(DemoFile, FlippedImageBytesFailTheChecksum) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "f.h5";
  Write(p, testing::RandomDemonstration(1, 32, 32, 4));
  std::string bytes;
  {
    std::ifstream in(p, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // The images dominate the file: a flip in its middle lands in observation pixels.
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x5a);
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
  BufferError e = ReadError(p);
  EXPECT_EQ(e.kind(), Kind::kCorrupt);
  EXPECT_TRUE(e.field().starts_with("observations/")) << e.what();
  EXPECT_NO_THROW(ReadHeader(p));  // the header is intact; only the data read detects it
}

TEST(DemoFile, UnknownSchemaVersion) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "v.h5";
  Write(p, testing::RandomDemonstration(1));
  {
    RawFile raw(p);
    std::int64_t v = 99;
    hid_t a = H5Aopen(raw.id, "schema_version", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  }
  BufferError e = ReadError(p);
  EXPECT_EQ(e.kind(), Kind::kSchemaVersion);
  EXPECT_EQ(e.field(), "@schema_version");
  EXPECT_EQ(e.expected(), "1");
  EXPECT_EQ(e.got(), "99");
}

TEST(DemoFile, NanInLabelsNamesFileAndField) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "n.h5";
  Demonstration d = testing::RandomDemonstration(1);
  Write(p, d);
  {
    RawFile raw(p);
    std::vector<double> rows(d.obs_label.size() * 4, 0.0);
    rows[5] = std::nan("");
    hid_t ds = H5Dopen2(raw.id, "observations/label", H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data());
    H5Dclose(ds);
  }
  BufferError e = ReadError(p);
  EXPECT_EQ(e.kind(), Kind::kInvalid);
  EXPECT_EQ(e.file(), p.string());
  EXPECT_EQ(e.field(), "observations/label");
  EXPECT_EQ(e.expected(), "finite values");
}

TEST(DemoFile, MismatchedShapes) {
  testing::TempDir dir;
  const fs::path p = dir.path() / "s.h5";
  Write(p, testing::RandomDemonstration(1, 16, 16, 4));
  {
    RawFile raw(p);
    H5Ldelete(raw.id, "observations/label", H5P_DEFAULT);
    hsize_t dims[2] = {3, 4};
    std::vector<double> rows(12, 0.0);
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t ds = H5Dcreate2(raw.id, "observations/label", H5T_IEEE_F64LE, space, H5P_DEFAULT,
                          H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data());
    H5Dclose(ds);
    H5Sclose(space);
  }
  BufferError e = ReadError(p);
  EXPECT_EQ(e.kind(), Kind::kShape);
  EXPECT_EQ(e.field(), "observations/label");
  EXPECT_EQ(e.expected(), "shape (4, 4)");
  EXPECT_EQ(e.got(), "(3, 4)");
}

TEST(DemoFile, RandomCorruptionNeverCrashes) {
  // Property: any byte flips or truncation of a valid file load or throw BufferError.
  testing::TempDir dir;
  const fs::path good = dir.path() / "good.h5";
  Write(good, testing::RandomDemonstration(9, 8, 8, 2, 3));
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::mt19937 gen(1234);
  int loaded = 0, errors = 0;
  for (int trial = 0; trial < 150; ++trial) {
    std::string b = bytes;
    std::uniform_int_distribution<size_t> pos(0, b.size() - 1);
    const int flips = 1 + static_cast<int>(gen() % 8);
    for (int k = 0; k < flips; ++k) b[pos(gen)] = static_cast<char>(gen());
    if (trial % 5 == 0) b.resize(pos(gen));
    const fs::path p = dir.path() / (std::to_string(trial) + "-corrupt.h5");
    std::ofstream(p, std::ios::binary) << b;
    try {
      Read(p);
      ++loaded;
    } catch (const BufferError&) {
      ++errors;
    }
  }
  EXPECT_EQ(loaded + errors, 150);
  EXPECT_GT(errors, 0);
}

}  // namespace
}  // namespace rarbot::demofile
