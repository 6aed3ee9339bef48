// The V4L2 backend against the kernel's vivid driver (run inside the VM of
// tests/capture/vm/run-capture-vm.sh, which loads vivid and turns its on-screen text off).
// vivid's default test pattern is the 75 % colour bar: eight vertical bars (white, yellow,
// cyan, green, magenta, red, blue, black). Every offered pixel format the station converts
// is captured and compared pixel by pixel with the bars captured in RGB24.
#include <cstdlib>
#include <map>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "capture/devices.h"
#include "capture/v4l2_source.h"

namespace artiface::capture {
namespace {

std::string VividDevice() {
  const char* d = std::getenv("ARTIFACE_VIVID_DEVICE");
  if (d && *d) return d;
  for (const auto& info : ListV4l2Devices())
    if (info.details.find("driver vivid") != std::string::npos) return info.spec.substr(5);
  return "";
}

constexpr int kW = 640, kH = 360;

cv::Mat Capture(const std::string& dev, const std::string& fourcc, V4l2Source** keep = nullptr) {
  CameraControls c;
  c.pixel_format = fourcc;
  c.width = kW;
  c.height = kH;
  V4l2Source src(dev, c);
  src.Open();
  EXPECT_EQ(src.width(), kW);
  EXPECT_EQ(src.height(), kH);
  src.Start();
  Frame f;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(src.Read(f));
  src.Stop();
  (void)keep;
  return f.image;
}

// Tolerance per format (max abs difference per channel from the RGB24 capture), and the
// margin around bar edges and the image border left out of the comparison.
struct Rule {
  int tolerance;
  int margin;
  const char* why;
};
Rule RuleFor(RawLayout l) {
  switch (l) {
    case RawLayout::kRgb24:
    case RawLayout::kBgr24:
    case RawLayout::kBgrx32:
    case RawLayout::kXbgr32Rgb:
      return {0, 0, "the same 8-bit values in another byte order"};
    case RawLayout::kBayerRggb8:
    case RawLayout::kBayerBggr8:
    case RawLayout::kBayerGrbg8:
    case RawLayout::kBayerGbrg8:
      return {0, 2, "inside a bar every neighbour has the bar's colour: demosaicing is exact"};
    case RawLayout::kGray8:
    case RawLayout::kGray16Le:
      return {2, 0, "luma of the bars, rounded by vivid and by us"};
    case RawLayout::kMjpeg:
      return {12, 8, "JPEG is lossy"};
    default:
      return {3, 2, "8-bit Y'CbCr round trip (BT.601, limited range), chroma at bar edges"};
  }
}

TEST(Vivid, EveryOfferedFormatConvertsToTheColourBars) {
  const std::string dev = VividDevice();
  if (dev.empty()) {
    GTEST_SKIP() << "no vivid device here (this test runs in the VM of "
                    "tests/capture/vm/run-capture-vm.sh, ctest capture/vm)";
  }
  V4l2Source probe(dev);
  probe.Open();
  const std::vector<uint32_t> offered = probe.offered_formats();
  probe.Close();
  ASSERT_FALSE(offered.empty());

  const cv::Mat ref = Capture(dev, "RGB3");
  ASSERT_EQ(ref.type(), CV_8UC3);
  // The reference is the colour bar: 8 bars, each one colour, in the standard order.
  const int bar = kW / 8;
  const int order[8][3] = {{1, 1, 1}, {1, 1, 0}, {0, 1, 1}, {0, 1, 0},
                           {1, 0, 1}, {1, 0, 0}, {0, 0, 1}, {0, 0, 0}};  // R, G, B high?
  for (int b = 0; b < 8; ++b) {
    const cv::Vec3b c = ref.at<cv::Vec3b>(kH / 2, b * bar + bar / 2);
    EXPECT_EQ(c[2] > 100, order[b][0] == 1) << "bar " << b;
    EXPECT_EQ(c[1] > 100, order[b][1] == 1) << "bar " << b;
    EXPECT_EQ(c[0] > 100, order[b][2] == 1) << "bar " << b;
    int64_t off = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = b * bar; x < (b + 1) * bar; ++x) off += ref.at<cv::Vec3b>(y, x) != c;
    EXPECT_EQ(off, 0) << "bar " << b << " of the RGB24 reference is not uniform";
  }
  // vivid's luma formats carry BT.709 luma of the bars (v4l2-tpg: 0.2126 R + 0.7152 G +
  // 0.0722 B), full range.
  cv::Mat ref_grey(ref.size(), CV_8UC1);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const cv::Vec3b p = ref.at<cv::Vec3b>(y, x);
      ref_grey.at<uint8_t>(y, x) =
          cv::saturate_cast<uint8_t>(0.2126 * p[2] + 0.7152 * p[1] + 0.0722 * p[0]);
    }

  int tested = 0;
  std::string skipped;
  for (uint32_t f : offered) {
    RawLayout layout;
    const std::string name = FourccName(f);
    if (!V4l2LayoutOf(f, &layout)) {
      skipped += " " + name;
      continue;
    }
    SCOPED_TRACE("format " + name);
    const cv::Mat img = Capture(dev, name);
    const Rule rule = RuleFor(layout);
    const cv::Mat& expected = img.channels() == 1 ? ref_grey : ref;
    ASSERT_EQ(img.size(), expected.size());
    ASSERT_EQ(img.type(), expected.type());
    int64_t bad = 0, compared = 0;
    int worst = 0;
    for (int y = rule.margin; y < kH - rule.margin; ++y) {
      for (int x = rule.margin; x < kW - rule.margin; ++x) {
        const int dx = x % bar;
        if (rule.margin && (dx < rule.margin || dx >= bar - rule.margin)) continue;
        ++compared;
        int d = 0;
        for (int c = 0; c < img.channels(); ++c)
          d = std::max(d, std::abs(int{img.ptr(y)[x * img.channels() + c]} -
                                   int{expected.ptr(y)[x * img.channels() + c]}));
        worst = std::max(worst, d);
        bad += d > rule.tolerance;
      }
    }
    if (img.channels() == 1) {
      std::printf("vivid %s bars (got/expected):", name.c_str());
      for (int b = 0; b < 8; ++b)
        std::printf(" %d/%d", img.at<uint8_t>(kH / 2, b * bar + bar / 2),
                    ref_grey.at<uint8_t>(kH / 2, b * bar + bar / 2));
      std::printf("\n");
    }
    std::printf("vivid %s (%s): %lld pixels compared, max difference %d (tolerance %d: %s)\n",
                name.c_str(), RawLayoutName(layout), static_cast<long long>(compared), worst,
                rule.tolerance, rule.why);
    EXPECT_EQ(bad, 0) << name << ": " << bad << " pixels beyond the tolerance, worst " << worst;
    ++tested;
  }
  std::printf("vivid: %d formats checked; offered but not converted by the station:%s\n", tested,
              skipped.empty() ? " none" : skipped.c_str());
  EXPECT_GE(tested, 5);
}

TEST(Vivid, MmapStreamingSequenceControlsAndRegistry) {
  const std::string dev = VividDevice();
  if (dev.empty()) GTEST_SKIP() << "no vivid device here (runs in the VM, ctest capture/vm)";
  CameraControls c;
  c.pixel_format = "YUYV";
  c.width = 320;
  c.height = 180;
  c.fps = 30;
  c.gain = 10;
  auto src = OpenSource("v4l2:" + dev, c);
  auto* v = dynamic_cast<V4l2Source*>(src.get());
  ASSERT_NE(v, nullptr);
  EXPECT_NEAR(v->nominal_fps(), 30, 0.5);
  v->Start();
  std::printf("vivid: %zu buffers exported as dmabuf\n", v->dmabuf_fds().size());
  Frame f;
  int64_t last = -1, last_ts = 0;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(v->Read(f));
    if (last >= 0) {
      EXPECT_GT(f.sequence, last);
      EXPECT_GT(f.timestamp_ns, last_ts);
    }
    last = f.sequence;
    last_ts = f.timestamp_ns;
  }
  v->Stop();
  EXPECT_EQ(v->stats().frames_delivered, 10);
  CameraControls bad;
  bad.pixel_format = "ZZZZ";
  EXPECT_THROW(OpenSource("v4l2:" + dev, bad), CaptureError);
  CameraControls wb;
  wb.exposure_us = 1e9;  // out of any range
  EXPECT_THROW(OpenSource("v4l2:" + dev, wb), CaptureError);
  bool listed = false;
  for (const auto& d : ListDevices().devices) listed = listed || d.spec == "v4l2:" + dev;
  EXPECT_TRUE(listed);
}

}  // namespace
}  // namespace artiface::capture
