#include "../../../cpp/src/buffer/manifest.h"  // private header of the buffer component

#include <gtest/gtest.h>

#include <fstream>

#include "test_support.h"

namespace rarbot::manifest {
namespace {

using Kind = BufferError::Kind;

DemoEntry Entry(int i) {
  DemoEntry e;
  e.name = DemoName(i);
  e.file = e.name + ".h5";
  e.object_id = "obj" + std::to_string(i);
  e.object_class = "mug";
  e.task = "grasp";
  e.split = "train";
  e.num_observations = 10 + i;
  e.image_height = 16;
  e.image_width = 24;
  e.sha256 = std::string(64, 'a');
  return e;
}

BufferError ReadError(const std::string& text) {
  testing::TempDir dir;
  std::ofstream(dir.path() / "manifest.json") << text;
  try {
    Read(dir.path());
  } catch (const BufferError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for " << text;
  return BufferError(Kind::kInvalid, "", "", "", "");
}

TEST(Manifest, Names) {
  EXPECT_EQ(DemoName(7), "demo_00007");
  EXPECT_EQ(DemoName(123456), "demo_123456");
  EXPECT_EQ(DemoIndex("demo_00042"), 42);
  EXPECT_FALSE(DemoIndex("demo_42"));
  EXPECT_FALSE(DemoIndex(".tmp-1-demo_00001"));
}

TEST(Manifest, RoundTrip) {
  testing::TempDir dir;
  Write(dir.path(), {});
  EXPECT_TRUE(Read(dir.path()).empty());
  Write(dir.path(), {Entry(0), Entry(1)});
  auto back = Read(dir.path());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].name, "demo_00001");
  EXPECT_EQ(back[1].num_observations, 11);
  EXPECT_EQ(back[1].image_width, 24);
  EXPECT_EQ(back[0].sha256, std::string(64, 'a'));
}

TEST(Manifest, Errors) {
  EXPECT_EQ(ReadError("{not json").expected(), "valid JSON");
  EXPECT_EQ(ReadError("[]").expected(), "a JSON object");
  EXPECT_EQ(ReadError(R"({"format": "x", "schema_version": 1, "demos": []})").field(), "format");
  BufferError v = ReadError(R"({"format": "rarbot.buffer", "schema_version": 99, "demos": []})");
  EXPECT_EQ(v.kind(), Kind::kSchemaVersion);
  EXPECT_EQ(v.got().substr(0, 6), "number");
  const std::string entry =
      R"({"name": "demo_00000", "file": "demo_00000.h5", "object_id": "a", "object_class": "b", "task": "grasp",
          "split": "train", "num_observations": 3, "image_height": 16, "image_width": 16, "sha256": "SHA"})";
  BufferError s =
      ReadError(R"({"format": "rarbot.buffer", "schema_version": 1, "demos": [)" + entry + "]}");
  EXPECT_EQ(s.field(), "demos[0].sha256");
  EXPECT_NE(std::string(s.what()).find("manifest.json"), std::string::npos);
  std::string no_count = entry;
  no_count.replace(no_count.find("\"num_observations\": 3"), 21, "\"num_observations\": -3");
  EXPECT_EQ(
      ReadError(R"({"format": "rarbot.buffer", "schema_version": 1, "demos": [)" + no_count + "]}")
          .field(),
      "demos[0].num_observations");
  testing::TempDir empty;
  try {
    Read(empty.path());
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.kind(), Kind::kNotFound);
  }
}

TEST(Manifest, DuplicateNames) {
  testing::TempDir dir;
  Write(dir.path(), {Entry(0), Entry(0)});
  try {
    Read(dir.path());
    FAIL();
  } catch (const BufferError& e) {
    EXPECT_EQ(e.field(), "demos[1].name");
  }
}

}  // namespace
}  // namespace rarbot::manifest
