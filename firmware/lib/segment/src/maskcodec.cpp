// Mask encoding, as firmware/docs/mask-encoding.md defines it (the Python twin is
// host/poolcap/maskcodec.py; both are tested against tests/vectors/mask/).
#include <poolcap/segment.h>

#include <zstd.h>

#include <cstring>
#include <string>

namespace poolcap::segment {
namespace {

constexpr uint8_t kVersion = 1;
constexpr uint8_t kFlagZstd = 0x01;
constexpr size_t kMaxPixels = size_t(1) << 28;  // 16384 x 16384: beyond any camera we support

void put_varint(std::vector<uint8_t>& out, uint64_t v) {
  while (v >= 0x80) {
    out.push_back(uint8_t(v) | 0x80);
    v >>= 7;
  }
  out.push_back(uint8_t(v));
}

// Reads one LEB128 varint at p (advances it); throws at the end of the buffer or past 64 bits.
uint64_t get_varint(const uint8_t*& p, const uint8_t* end, const char* what) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (p == end) throw MaskFormatError(std::string("mask: truncated varint in ") + what);
    uint8_t b = *p++;
    v |= uint64_t(b & 0x7f) << shift;
    if (!(b & 0x80)) return v;
  }
  throw MaskFormatError(std::string("mask: varint longer than 64 bits in ") + what);
}

// Run lengths of the row-major mask, alternating background/foreground, first run background.
// Masks are long runs of 0 or 255: eight pixels at a time are skipped while they all continue
// the current run (other non-zero values take the byte path, with the same result).
std::vector<uint8_t> runs_of(const cv::Mat& mask) {
  std::vector<uint8_t> out;
  out.reserve(256);
  bool cur = false;
  uint64_t run = 0;
  const bool flat = mask.isContinuous();
  const int rows = flat ? 1 : mask.rows;
  const size_t cols = flat ? mask.total() : size_t(mask.cols);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* row = mask.ptr<uint8_t>(y);
    for (size_t x = 0; x < cols; ++x) {
      if ((x & 7) == 0) {
        const uint64_t same = cur ? ~uint64_t(0) : 0;
        uint64_t word;
        while (x + 8 <= cols && (std::memcpy(&word, row + x, 8), word == same)) {
          run += 8;
          x += 8;
        }
        if (x == cols) break;
      }
      bool v = row[x] != 0;
      if (v != cur) {
        put_varint(out, run);
        run = 0;
        cur = v;
      }
      ++run;
    }
  }
  put_varint(out, run);
  return out;
}

}  // namespace

std::vector<uint8_t> encode_mask(const cv::Mat& mask, bool allow_zstd) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw MaskFormatError("encode_mask: need a non-empty CV_8UC1 mask");
  std::vector<uint8_t> body = runs_of(mask);
  std::vector<uint8_t> out;
  uint8_t flags = 0;
  std::vector<uint8_t> packed;
  if (allow_zstd) {
    packed.resize(ZSTD_compressBound(body.size()));
    size_t n = ZSTD_compress(packed.data(), packed.size(), body.data(), body.size(), 3);
    // Only worth it when it saves bytes: small masks are often smaller as plain runs.
    if (!ZSTD_isError(n) && n < body.size()) {
      packed.resize(n);
      flags |= kFlagZstd;
    }
  }
  out.reserve(8 + body.size());
  out.push_back(uint8_t(kVersion << 4 | flags));
  put_varint(out, uint64_t(mask.cols));
  put_varint(out, uint64_t(mask.rows));
  const auto& payload = (flags & kFlagZstd) ? packed : body;
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

cv::Mat decode_mask(const uint8_t* data, size_t size) {
  const uint8_t* p = data;
  const uint8_t* end = data + size;
  if (size < 1) throw MaskFormatError("mask: empty buffer");
  uint8_t head = *p++;
  if ((head >> 4) != kVersion)
    throw MaskFormatError("mask: unsupported version " + std::to_string(head >> 4) +
                          " (this build reads version 1)");
  if (head & 0x0e) throw MaskFormatError("mask: reserved flag bits set");
  uint64_t w = get_varint(p, end, "width");
  uint64_t h = get_varint(p, end, "height");
  if (w == 0 || h == 0 || w > 16384 || h > 16384 || w * h > kMaxPixels)
    throw MaskFormatError("mask: bad size " + std::to_string(w) + "x" + std::to_string(h));

  std::vector<uint8_t> unpacked;
  if (head & kFlagZstd) {
    unsigned long long n = ZSTD_getFrameContentSize(p, size_t(end - p));
    // Each run is at least one varint byte and there are at most w*h+1 runs.
    if (n == ZSTD_CONTENTSIZE_ERROR || n == ZSTD_CONTENTSIZE_UNKNOWN || n > 10 * (w * h + 1))
      throw MaskFormatError("mask: bad zstd frame");
    unpacked.resize(size_t(n));
    size_t got = ZSTD_decompress(unpacked.data(), unpacked.size(), p, size_t(end - p));
    if (ZSTD_isError(got) || got != n) throw MaskFormatError("mask: corrupt zstd frame");
    p = unpacked.data();
    end = p + unpacked.size();
  }

  cv::Mat mask(int(h), int(w), CV_8UC1, cv::Scalar(0));
  uint8_t* px = mask.data;  // freshly allocated: continuous
  const uint64_t total = w * h;
  uint64_t pos = 0;
  bool fg = false;
  bool first = true;
  while (pos < total) {
    uint64_t run = get_varint(p, end, "run lengths");
    if (run == 0 && !first) throw MaskFormatError("mask: zero-length run (not canonical)");
    if (run > total - pos) throw MaskFormatError("mask: runs exceed width x height");
    if (fg) std::fill(px + pos, px + pos + run, uint8_t(255));
    pos += run;
    fg = !fg;
    first = false;
  }
  if (p != end) throw MaskFormatError("mask: trailing bytes after the last run");
  return mask;
}

}  // namespace poolcap::segment
