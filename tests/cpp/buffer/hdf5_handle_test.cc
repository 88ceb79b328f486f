#include "../../../cpp/src/buffer/hdf5_handle.h"  // private header of the buffer component

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "test_support.h"

namespace rarbot::h5 {
namespace {

using Kind = BufferError::Kind;

TEST(Hdf5Handle, AttributesRoundTrip) {
  testing::TempDir dir;
  const auto path = dir.path() / "a.h5";
  {
    File f = CreateFile(path);
    WriteStringAttribute(f, f.handle, "s", "héllo");
    WriteInt64Attribute(f, f.handle, "i", -42);
    WriteDoubleAttribute(f, f.handle, "d", 0.125);
    WriteStringAttribute(f, f.handle, "bad_utf8", "caf\xc3(");  // a damaged two-byte sequence
    f.handle.Close(f.path, "file");
  }
  File f = OpenFileReadOnly(path);
  EXPECT_EQ(ReadStringAttribute(f, f.handle, "", "s"), "héllo");
  EXPECT_EQ(ReadInt64Attribute(f, f.handle, "", "i"), -42);
  EXPECT_EQ(ReadDoubleAttribute(f, f.handle, "", "d"), 0.125);
  EXPECT_DOUBLE_EQ(ReadDoubleAttribute(f, f.handle, "", "i"), -42.0);  // integers read as numbers
  EXPECT_TRUE(HasAttribute(f, f.handle, "s"));
  EXPECT_FALSE(HasAttribute(f, f.handle, "nope"));
  try {
    ReadInt64Attribute(f, f.handle, "", "s");
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "@s");
    EXPECT_EQ(e.expected(), "an integer attribute");
    EXPECT_EQ(e.file(), path.string());
  }
  try {
    ReadStringAttribute(f, f.handle, "", "bad_utf8");
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.expected(), "UTF-8 text");
  }
  try {
    ReadStringAttribute(f, f.handle, "trajectory", "missing");
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "trajectory@missing");
    EXPECT_EQ(e.got(), "missing");
  }
}

TEST(Hdf5Handle, DatasetsRoundTripWithChecksumAndGzip) {
  testing::TempDir dir;
  const auto path = dir.path() / "d.h5";
  std::vector<float> data(2 * 3 * 5);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<float>(i) * 0.5f;
  {
    File f = CreateFile(path);
    CreateGroup(f, "g");
    WriteDataset(f, "g/x", Dtype::kF32, {2, 3, 5}, data.data(), {{1, 3, 5}, 4, true});
    WriteDataset(f, "y", Dtype::kF32, {2, 3, 5}, data.data());
    f.handle.Close(f.path, "file");
  }
  File f = OpenFileReadOnly(path);
  for (const char* name : {"g/x", "y"}) {
    EXPECT_EQ(DatasetDims(f, name, Dtype::kF32), (std::vector<hsize_t>{2, 3, 5}));
    std::vector<float> back(data.size());
    ReadDataset(f, name, Dtype::kF32, back.data());
    EXPECT_EQ(back, data) << name;
  }
  try {
    DatasetDims(f, "y", Dtype::kF64);
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kShape);
    EXPECT_EQ(e.field(), "y");
    EXPECT_EQ(e.expected(), "dtype float64");
  }
  try {
    DatasetDims(f, "g/missing/deeper", Dtype::kF32);
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kCorrupt);
    EXPECT_EQ(e.field(), "g/missing/deeper");
  }
  EXPECT_EQ(ListGroup(f, "/"), (std::vector<std::string>{"g", "y"}));
}

TEST(Hdf5Handle, NotHdf5IsCorruptAndSilent) {
  testing::TempDir dir;
  const auto path = dir.path() / "junk.h5";
  std::ofstream(path) << "this is not an HDF5 file";
  // HDF5 would print its error stack to stderr; Quiet() turns that off.
  ::testing::internal::CaptureStderr();
  try {
    OpenFileReadOnly(path);
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kCorrupt);
    EXPECT_EQ(e.field(), "file");
    EXPECT_NE(e.got().find("HDF5"), std::string::npos) << e.got();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_THROW(OpenFileReadOnly(dir.path() / "absent.h5"), BufferError);
  EXPECT_THROW(CreateFile(path), BufferError);  // never overwrites
}

}  // namespace
}  // namespace rarbot::h5
