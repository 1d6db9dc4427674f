// The C++ mask codec against the shared vectors in tests/vectors/mask/ (the Python codec reads
// the same files in tests/test_segment_maskcodec.py).
#include <poolcap/segment.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <iterator>

using namespace poolcap::segment;

namespace {
const std::string kDir = std::string(POOLCAP_SOURCE_ROOT) + "/tests/vectors/mask/";

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

nlohmann::json index() {
  std::ifstream f(kDir + "vectors.json");
  return nlohmann::json::parse(f);
}
}  // namespace

TEST(MaskCodec, DecodesEveryValidVector) {
  auto idx = index();
  ASSERT_GE(idx["valid"].size(), 6u);
  for (const auto& v : idx["valid"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    cv::Mat want = cv::imread(kDir + v["mask"].get<std::string>(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(want.empty());
    cv::Mat got = decode_mask(read_bytes(kDir + v["encoded"].get<std::string>()));
    ASSERT_EQ(got.size(), want.size());
    EXPECT_EQ(cv::countNonZero(got != (want > 0) ), 0);
  }
}

TEST(MaskCodec, EncodesPlainVectorsByteForByte) {
  for (const auto& v : index()["valid"]) {
    if (v["zstd"].get<bool>()) continue;
    SCOPED_TRACE(v["name"].get<std::string>());
    cv::Mat m = cv::imread(kDir + v["mask"].get<std::string>(), cv::IMREAD_GRAYSCALE);
    EXPECT_EQ(encode_mask(m), read_bytes(kDir + v["encoded"].get<std::string>()));
  }
}

TEST(MaskCodec, ZstdRoundTripsAndIsSmallerForTheSwimmer) {
  cv::Mat m = cv::imread(kDir + "swimmer_640x360.png", cv::IMREAD_GRAYSCALE);
  auto plain = encode_mask(m);
  auto packed = encode_mask(m, true);
  EXPECT_EQ(packed[0], 0x11);
  EXPECT_LT(packed.size(), plain.size());
  EXPECT_EQ(cv::countNonZero(decode_mask(packed) != m), 0);
  // A swimmer-sized mask fits the store's budget (DESIGN.md §5: <= 2 KB per 640x360 frame).
  EXPECT_LT(plain.size(), 2048u);
}

TEST(MaskCodec, ZstdIsSkippedWhenItWouldNotHelp) {
  cv::Mat m = cv::imread(kDir + "tiny_4x3.png", cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(encode_mask(m, true), encode_mask(m, false));
}

TEST(MaskCodec, RejectsEveryInvalidVectorWithTheDocumentedReason) {
  auto idx = index();
  ASSERT_GE(idx["invalid"].size(), 8u);
  for (const auto& v : idx["invalid"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    auto bytes = read_bytes(kDir + v["encoded"].get<std::string>());
    try {
      decode_mask(bytes);
      ADD_FAILURE() << "decoded without error";
    } catch (const MaskFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(v["error"].get<std::string>()), std::string::npos)
          << e.what();
    }
  }
}

TEST(MaskCodec, RandomMasksRoundTrip) {
  cv::RNG rng(7);
  for (int i = 0; i < 50; ++i) {
    cv::Mat m(rng.uniform(1, 50), rng.uniform(1, 70), CV_8UC1);
    rng.fill(m, cv::RNG::UNIFORM, 0, 2);
    if (i % 3 == 0) cv::GaussianBlur(m * 255, m, cv::Size(5, 5), 0);
    cv::Mat bin = m > 0;
    EXPECT_EQ(cv::countNonZero(decode_mask(encode_mask(bin, i % 2 == 0)) != bin), 0);
  }
}

TEST(MaskCodec, RejectsWrongInputType) {
  EXPECT_THROW(encode_mask(cv::Mat()), MaskFormatError);
  EXPECT_THROW(encode_mask(cv::Mat(4, 4, CV_8UC3)), MaskFormatError);
}

// The encoder skips eight pixels at a time inside runs: random masks of every kind (runs of all
// lengths, values other than 255, views with a row stride) decode to what was encoded.
TEST(MaskCodec, RandomMasksOfEveryKindRoundTrip) {
  cv::RNG rng(9);
  for (int t = 0; t < 200; ++t) {
    const int w = 1 + rng.uniform(0, 90), h = 1 + rng.uniform(0, 40);
    cv::Mat big(h + 4, w + 9, CV_8UC1, cv::Scalar(0));
    cv::Mat m = (t % 2) ? big(cv::Rect(3, 2, w, h)) : cv::Mat(h, w, CV_8UC1, cv::Scalar(0));
    const int blobs = rng.uniform(0, 6);
    for (int b = 0; b < blobs; ++b)
      cv::rectangle(m, cv::Rect(rng.uniform(0, w), rng.uniform(0, h), rng.uniform(1, 40), rng.uniform(1, 10)),
                    cv::Scalar(t % 3 == 0 ? rng.uniform(1, 256) : 255), -1);
    if (t % 5 == 0) m.setTo(255);
    cv::Mat got = decode_mask(encode_mask(m, t % 4 == 0));
    ASSERT_EQ(got.size(), m.size());
    EXPECT_EQ(cv::countNonZero((got != 0) != (m != 0)), 0) << "trial " << t;
  }
}
