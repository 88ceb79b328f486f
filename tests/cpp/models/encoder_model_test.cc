#include "rarbot/models/encoder_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "python_fixtures.h"

namespace rarbot {
namespace {

using ::testing::HasSubstr;

RgbdImage EncoderInput() {
  const auto dir = testing::ModelFixtures();
  RgbdImage img(32, 32);
  img.rgb = testing::ReadRaw<std::uint8_t>(dir / "encoder_rgb.u8");
  img.depth = testing::ReadRaw<float>(dir / "encoder_depth.f32");
  return img;
}

TEST(EncoderModel, ParityAndManifestFields) {
  const auto dir = testing::ModelFixtures();
  auto enc = EncoderModel::Load(dir / "encoder");
  EXPECT_EQ(enc.Dim(), 16);
  EXPECT_EQ(enc.EncoderName(), "tiny");
  EXPECT_EQ(enc.WeightsHash(), "0123456789ab");
  const auto eager = testing::ReadRaw<float>(dir / "encoder_eager.f32");
  const auto ts = testing::ReadRaw<float>(dir / "encoder_ts.f32");
  const auto e = enc.Encode(EncoderInput());
  ASSERT_EQ(e.size(), 16u);
  double norm = 0;
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(e[i], eager[i], 1e-5);
    EXPECT_NEAR(e[i], ts[i], 1e-5);
    norm += e[i] * e[i];
  }
  EXPECT_NEAR(std::sqrt(norm), 1.0, 1e-5);
  std::vector<float> buf(16);
  enc.Encode(EncoderInput(), buf);
  EXPECT_EQ(buf, e);
}

TEST(EncoderModel, RejectsBadInputAndBuffer) {
  auto enc = EncoderModel::Load(testing::ModelFixtures() / "encoder");
  std::vector<float> small(3);
  try {
    enc.Encode(EncoderInput(), small);
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("encoder.dim = 16"));
  }
  EXPECT_THROW(enc.Encode(RgbdImage(16, 16)), ModelError);
  RgbdImage nan = EncoderInput();
  nan.depth[0] = std::nanf("");
  EXPECT_THROW(enc.Encode(nan), ModelError);
}

TEST(EncoderModel, RejectsAlignmentManifest) {
  try {
    EncoderModel::Load(testing::ModelFixtures() / "alignment");
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'kind': expected \"encoder\""));
  }
}

}  // namespace
}  // namespace rarbot
