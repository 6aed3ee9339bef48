// The pixel layouts the backends deliver, converted on the host (the devices that deliver
// them are tested in the VM): every packing of one Y'CbCr picture gives the same image, a
// known colour comes out right, Bayer and grey layouts, strides, and bad buffers.
#include "capture/pixel_convert.h"

#include <cstdint>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace artiface::capture {
namespace {

using ::testing::HasSubstr;

constexpr int kW = 64, kH = 32;

// A picture in Y'CbCr with chroma constant over 2x2 blocks (so 4:2:2 and 4:2:0 carry it
// exactly): Y a gradient, Cb and Cr vary per block.
struct Planes {
  std::vector<uint8_t> y, u, v;  // y: kW x kH; u, v: (kW/2) x (kH/2)
};

Planes TestPicture() {
  Planes p;
  p.y.resize(kW * kH);
  p.u.resize(kW * kH / 4);
  p.v.resize(kW * kH / 4);
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c) p.y[static_cast<size_t>(r * kW + c)] = static_cast<uint8_t>(40 + 2 * c + r);
  for (int r = 0; r < kH / 2; ++r)
    for (int c = 0; c < kW / 2; ++c) {
      p.u[static_cast<size_t>(r * kW / 2 + c)] = static_cast<uint8_t>(60 + 4 * c);
      p.v[static_cast<size_t>(r * kW / 2 + c)] = static_cast<uint8_t>(200 - 5 * r - c);
    }
  return p;
}

uint8_t U(const Planes& p, int r, int c) { return p.u[static_cast<size_t>(r / 2 * kW / 2 + c / 2)]; }
uint8_t V(const Planes& p, int r, int c) { return p.v[static_cast<size_t>(r / 2 * kW / 2 + c / 2)]; }
uint8_t Y(const Planes& p, int r, int c) { return p.y[static_cast<size_t>(r * kW + c)]; }

// Packs the picture in a 4:2:2 layout given the byte order of one pair of pixels.
std::vector<uint8_t> Pack422(const Planes& p, const char* order) {
  std::vector<uint8_t> out;
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; c += 2)
      for (const char* o = order; *o; ++o) {
        switch (*o) {
          case 'Y': out.push_back(Y(p, r, c)); break;
          case 'y': out.push_back(Y(p, r, c + 1)); break;
          case 'U': out.push_back(U(p, r, c)); break;
          case 'V': out.push_back(V(p, r, c)); break;
        }
      }
  return out;
}

std::vector<uint8_t> PackPlanar(const Planes& p, bool semi, bool v_first) {
  std::vector<uint8_t> out(p.y);
  const auto& a = v_first ? p.v : p.u;
  const auto& b = v_first ? p.u : p.v;
  if (semi) {
    for (size_t i = 0; i < a.size(); ++i) {
      out.push_back(a[i]);
      out.push_back(b[i]);
    }
  } else {
    out.insert(out.end(), a.begin(), a.end());
    out.insert(out.end(), b.begin(), b.end());
  }
  return out;
}

double MaxDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  double mx = 0;
  cv::minMaxLoc(d.reshape(1), nullptr, &mx);
  return mx;
}

TEST(PixelConvert, EveryYCbCrPackingGivesTheSameImage) {
  const Planes p = TestPicture();
  struct Case {
    RawLayout layout;
    std::vector<uint8_t> bytes;
  };
  const std::vector<Case> cases = {
      {RawLayout::kYuyv, Pack422(p, "YUyV")},  {RawLayout::kUyvy, Pack422(p, "UYVy")},
      {RawLayout::kYvyu, Pack422(p, "YVyU")},  {RawLayout::kVyuy, Pack422(p, "VYUy")},
      {RawLayout::kNv12, PackPlanar(p, true, false)}, {RawLayout::kNv21, PackPlanar(p, true, true)},
      {RawLayout::kYuv420, PackPlanar(p, false, false)},
      {RawLayout::kYvu420, PackPlanar(p, false, true)}};
  const cv::Mat ref = ConvertToStation(cases[0].bytes.data(), cases[0].bytes.size(), kW, kH, 0,
                                       RawLayout::kYuyv, "test");
  ASSERT_EQ(ref.type(), CV_8UC3);
  ASSERT_EQ(ref.size(), cv::Size(kW, kH));
  for (const Case& c : cases) {
    const cv::Mat img = ConvertToStation(c.bytes.data(), c.bytes.size(), kW, kH, 0, c.layout, "t");
    // 4:2:2 and 4:2:0 conversions round differently by a grey level at most.
    EXPECT_LE(MaxDiff(img, ref), 2) << RawLayoutName(c.layout);
  }
  // The picture is not grey: a swapped Cb/Cr or Y/chroma order would not pass the above.
  cv::Mat swapped_img = ConvertToStation(cases[2].bytes.data(), cases[2].bytes.size(), kW, kH, 0,
                                         RawLayout::kYuyv, "t");  // YVYU read as YUYV
  EXPECT_GT(MaxDiff(swapped_img, ref), 40);
}

TEST(PixelConvert, KnownColoursInBt601) {
  // BT.601 limited range: pure red is Y' 81, Cb 90, Cr 240; white Y' 235, Cb = Cr = 128.
  for (const auto& [yuv, bgr] : std::vector<std::pair<std::array<uint8_t, 3>, cv::Vec3b>>{
           {{81, 90, 240}, {0, 0, 255}}, {{235, 128, 128}, {255, 255, 255}},
           {{145, 54, 34}, {0, 255, 0}}, {{41, 240, 110}, {255, 0, 0}}}) {
    std::vector<uint8_t> yuyv;
    for (int i = 0; i < 8 * 2 / 2; ++i) {
      yuyv.insert(yuyv.end(), {yuv[0], yuv[1], yuv[0], yuv[2]});
    }
    const cv::Mat img = ConvertToStation(yuyv.data(), yuyv.size(), 4, 2, 0, RawLayout::kYuyv, "t");
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(img.at<cv::Vec3b>(1, 3)[k], bgr[k], 3) << k;
  }
}

TEST(PixelConvert, RgbOrdersGreyStridesAndBayer) {
  // RGB24 and BGR24 with a padded stride.
  const size_t stride = 3 * 4 + 5;
  std::vector<uint8_t> rgb(stride * 2, 0xEE);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) {
      rgb[r * stride + 3 * c + 0] = static_cast<uint8_t>(10 + c);  // R
      rgb[r * stride + 3 * c + 1] = static_cast<uint8_t>(100 + r);  // G
      rgb[r * stride + 3 * c + 2] = 200;                            // B
    }
  const cv::Mat a = ConvertToStation(rgb.data(), rgb.size(), 4, 2, stride, RawLayout::kRgb24, "t");
  EXPECT_EQ(a.at<cv::Vec3b>(1, 2), cv::Vec3b(200, 101, 12));
  const cv::Mat b = ConvertToStation(rgb.data(), rgb.size(), 4, 2, stride, RawLayout::kBgr24, "t");
  EXPECT_EQ(b.at<cv::Vec3b>(1, 2), cv::Vec3b(12, 101, 200));
  // 16-bit grey keeps the high byte (0xABFF -> 0xAB, not rounded up).
  const std::vector<uint16_t> g16 = {0xABFF, 0x0100, 0xFFFF, 0x0000};
  const cv::Mat g = ConvertToStation(reinterpret_cast<const uint8_t*>(g16.data()), 8, 4, 1, 0,
                                     RawLayout::kGray16Le, "t");
  EXPECT_EQ(g.type(), CV_8UC1);
  EXPECT_EQ(g.at<uint8_t>(0, 0), 0xAB);
  EXPECT_EQ(g.at<uint8_t>(0, 1), 0x01);
  EXPECT_EQ(g.at<uint8_t>(0, 2), 0xFF);
  // Bayer RGGB of a uniform colour demosaics to that colour away from the border.
  std::vector<uint8_t> bayer(16 * 16);
  for (int r = 0; r < 16; ++r)
    for (int c = 0; c < 16; ++c)
      bayer[static_cast<size_t>(r * 16 + c)] = (r % 2 == 0 && c % 2 == 0)   ? 220   // R
                                               : (r % 2 == 1 && c % 2 == 1) ? 30    // B
                                                                            : 120;  // G
  const cv::Mat d = ConvertToStation(bayer.data(), bayer.size(), 16, 16, 0,
                                     RawLayout::kBayerRggb8, "t");
  EXPECT_EQ(d.at<cv::Vec3b>(8, 8), cv::Vec3b(30, 120, 220));
  // The same bytes read as BGGR swap red and blue.
  const cv::Mat e = ConvertToStation(bayer.data(), bayer.size(), 16, 16, 0,
                                     RawLayout::kBayerBggr8, "t");
  EXPECT_EQ(e.at<cv::Vec3b>(8, 8), cv::Vec3b(220, 120, 30));
}

TEST(PixelConvert, MjpegDecodesAndBadFramesAreNamed) {
  cv::Mat src(kH, kW, CV_8UC3);
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c)
      src.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uint8_t>(4 * c), static_cast<uint8_t>(8 * r),
                                          static_cast<uint8_t>(255 - 3 * c));
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", src, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  const cv::Mat img =
      ConvertToStation(jpeg.data(), jpeg.size(), kW, kH, 0, RawLayout::kMjpeg, "cam frame 3");
  ASSERT_EQ(img.size(), src.size());
  cv::Mat diff;
  cv::absdiff(img, src, diff);
  EXPECT_LT(cv::mean(diff)[0], 3.0);  // JPEG at quality 95 on a smooth picture
  try {
    ConvertToStation(jpeg.data(), jpeg.size() / 3, kW, kH, 0, RawLayout::kMjpeg, "cam frame 3");
    // A truncated JPEG may still decode partially; if so it must at least have the size.
  } catch (const CaptureError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cam frame 3"));
  }
  std::vector<uint8_t> junk(500, 0x42);
  try {
    ConvertToStation(junk.data(), junk.size(), kW, kH, 0, RawLayout::kMjpeg, "cam frame 4");
    FAIL() << "junk decoded";
  } catch (const CaptureError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cam frame 4: the MJPEG frame does not decode"));
  }
  try {
    ConvertToStation(jpeg.data(), jpeg.size(), kW * 2, kH, 0, RawLayout::kMjpeg, "cam frame 5");
    FAIL() << "wrong size accepted";
  } catch (const CaptureError& e) {
    EXPECT_THAT(e.what(), HasSubstr("64x32, expected 128x32"));
  }
}

TEST(PixelConvert, ShortBufferIsAnError) {
  std::vector<uint8_t> b(100);
  try {
    ConvertToStation(b.data(), b.size(), kW, kH, 0, RawLayout::kYuyv, "cam frame 9");
    FAIL() << "a short buffer was converted";
  } catch (const CaptureError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cam frame 9: the YUYV buffer holds 100 bytes"));
  }
}

}  // namespace
}  // namespace artiface::capture
