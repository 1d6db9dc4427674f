// The clean-up rules of README.md, one case each, on a drawn frame: a dark body on mid-grey
// water, with bright and dark blobs around it.
#include "cleanup.h"
#include "surface.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

using namespace poolcap::segment;

namespace {
const cv::Size kProc(640, 360);

struct Scene {
  cv::Mat image{kProc, CV_8UC1, cv::Scalar(120)};
  cv::Mat fg{kProc, CV_8UC1, cv::Scalar(0)};
  void blob(cv::Point c, int r, int grey) {
    cv::circle(image, c, r, cv::Scalar(grey), -1);
    cv::circle(fg, c, r, cv::Scalar(255), -1);
  }
};

bool set_at(const cv::Mat& m, cv::Point p) { return m.at<uint8_t>(p) != 0; }

// Morphology radii from small to large: opening 0, 1, 2 with closing 1, 3, 5.
Config with_radii(int radii) {
  Config cfg;
  cfg.open_radius = radii;
  cfg.close_radius = 1 + 2 * radii;
  return cfg;
}

Scene body() {
  Scene s;
  cv::ellipse(s.image, {320, 200}, {120, 25}, 0, 0, 360, cv::Scalar(40), -1);
  cv::ellipse(s.fg, {320, 200}, {120, 25}, 0, 0, 360, cv::Scalar(255), -1);
  return s;
}
}  // namespace

TEST(Cleanup, BrightSmallDetachedBlobIsABubble) {
  Scene s = body();
  s.blob({100, 100}, 8, 230);  // bubble: bright, small, away from the body
  Config cfg;
  auto rep = Cleaner(cfg).run(s.fg, s.image, {}, {});
  EXPECT_EQ(rep.removed_bubbles, 1);
  EXPECT_FALSE(set_at(s.fg, {100, 100}));
  EXPECT_TRUE(set_at(s.fg, {320, 200}));
  EXPECT_EQ(rep.bbox, cv::Rect(200, 175, 241, 51));
}

TEST(Cleanup, BubbleTouchingTheBodyStays) {
  Scene s = body();
  s.blob({445, 200}, 8, 230);  // overlaps the ellipse's tip: one component with the body
  auto rep = Cleaner(Config{}).run(s.fg, s.image, {}, {});
  EXPECT_EQ(rep.removed_bubbles, 0);
  EXPECT_TRUE(set_at(s.fg, {450, 200}));
}

TEST(Cleanup, DarkDetachedPartStays) {
  Scene s = body();
  s.blob({520, 260}, 9, 35);  // a hand seen apart from the arm: dark, so not a bubble
  auto rep = Cleaner(Config{}).run(s.fg, s.image, {}, {});
  EXPECT_EQ(rep.removed_bubbles, 0);
  EXPECT_TRUE(set_at(s.fg, {520, 260}));
  // ... unless only the largest component is kept
  Scene t = body();
  t.blob({520, 260}, 9, 35);
  Config only;
  only.keep_largest_only = true;
  EXPECT_EQ(Cleaner(only).run(t.fg, t.image, {}, {}).removed_other, 1);
  EXPECT_FALSE(set_at(t.fg, {520, 260}));
}

TEST(Cleanup, LargeBrightBlobIsNotABubble) {
  Scene s = body();
  s.blob({100, 100}, 45, 230);  // 6362 px > 1 % of 230400: too big for a bubble
  auto rep = Cleaner(Config{}).run(s.fg, s.image, {}, {});
  EXPECT_EQ(rep.removed_bubbles, 0);
  EXPECT_TRUE(set_at(s.fg, {100, 100}));
}

TEST(Cleanup, SmallComponentsGoWhateverTheirBrightness) {
  Scene s = body();
  s.blob({50, 300}, 4, 40);  // ~50 px < 0.0004 * 230400 = 92 px
  auto rep = Cleaner(Config{}).run(s.fg, s.image, {}, {});
  EXPECT_EQ(rep.removed_small, 1);
  EXPECT_FALSE(set_at(s.fg, {50, 300}));
}

TEST(Cleanup, SpeckleIsOpenedAwayAndPinHolesClosed) {
  Scene s = body();
  s.fg.at<uint8_t>(30, 30) = 255;   // isolated pixel
  s.fg.at<uint8_t>(200, 320) = 0;   // pin hole in the body
  Cleaner(Config{}).run(s.fg, s.image, {}, {});
  EXPECT_FALSE(set_at(s.fg, {30, 30}));
  EXPECT_TRUE(set_at(s.fg, {320, 200}));
}

TEST(Cleanup, AboveTheSurfaceIsBackground) {
  Scene s = body();
  s.blob({320, 170}, 30, 40);  // head out of the water
  auto water = water_mask({{0.f, 180.f}, {639.f, 180.f}}, kProc);
  auto rep = Cleaner(Config{}).run(s.fg, s.image, water, {});
  EXPECT_FALSE(set_at(s.fg, {320, 160}));
  EXPECT_TRUE(set_at(s.fg, {320, 195}));
  EXPECT_GE(rep.bbox.y, 180);
}

TEST(Cleanup, PixelRuleDropsBrightPixelsAttachedToTheBody) {
  Config cfg;
  cfg.bubble_pixel_rule = true;
  Scene s = body();
  s.blob({445, 200}, 10, 230);
  cv::Mat bg(kProc, CV_32FC1, cv::Scalar(120));
  Cleaner(cfg).run(s.fg, s.image, {}, bg);
  EXPECT_FALSE(set_at(s.fg, {450, 200}));
  EXPECT_TRUE(set_at(s.fg, {320, 200}));
}

TEST(Surface, PolylineIsScaledAndExtendedToTheEdges) {
  auto line = scale_polyline({{100.f, 200.f}, {1180.f, 240.f}}, {1280, 720}, kProc);
  ASSERT_EQ(line.size(), 2u);
  EXPECT_FLOAT_EQ(line[0].x, 50.f);
  EXPECT_FLOAT_EQ(line[1].y, 120.f);
  cv::Mat w = water_mask(line, kProc);
  EXPECT_EQ(w.at<uint8_t>(95, 5), 0);     // above the flat extension on the left
  EXPECT_EQ(w.at<uint8_t>(105, 5), 255);
  EXPECT_EQ(w.at<uint8_t>(115, 635), 0);  // right end at 120
  EXPECT_EQ(w.at<uint8_t>(125, 635), 255);
}

TEST(Surface, DetectsABrightSurfaceBandAndRefusesAFlatImage) {
  cv::Mat img(kProc, CV_8UC1, cv::Scalar(90));
  cv::Mat noise(kProc, CV_8UC1);
  cv::randn(noise, 0, 6);
  img.rowRange(0, 100).setTo(200);  // the mirror-like underside of the surface
  img += noise;
  auto line = detect_surface(img);
  ASSERT_GE(line.size(), 5u);
  for (auto& p : line) EXPECT_NEAR(p.y, 100, 3);
  cv::Mat flat(kProc, CV_8UC1, cv::Scalar(90));
  flat += noise;
  EXPECT_TRUE(detect_surface(flat).empty());
}

// The pipeline tells the cleaner which rows the model never saw (above the surface): working on
// the rows below must give exactly the full-frame result, whatever the radii.
TEST(Cleanup, SkippingTheRowsAboveTheModelGivesTheSameResult) {
  cv::RNG rng(5);
  for (int radii = 0; radii < 3; ++radii) {
    const Config cfg = with_radii(radii);
    for (int trial = 0; trial < 8; ++trial) {
      const int top = 60 + 10 * trial;
      Scene s = body();
      cv::Mat noise(kProc, CV_8UC1);
      rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
      s.fg.setTo(255, noise > 235);  // speckle everywhere
      s.blob({100, top + 4}, 6, 230);  // a bubble just under the line (the air above is water-grey)
      s.blob({500, top + 2}, 3, 40);
      s.fg.rowRange(0, top).setTo(0);
      cv::Mat a = s.fg.clone(), b = s.fg.clone();
      auto ra = Cleaner(cfg).run(a, s.image, {}, {}, 0);
      auto rb = Cleaner(cfg).run(b, s.image, {}, {}, top);
      EXPECT_EQ(cv::countNonZero(a != b), 0) << "radii " << radii << " top " << top;
      EXPECT_EQ(ra.bbox, rb.bbox);
      EXPECT_EQ(ra.fg_fraction, rb.fg_fraction);
      EXPECT_EQ(ra.removed_bubbles, rb.removed_bubbles);
      EXPECT_EQ(ra.removed_small, rb.removed_small);
    }
  }
}

// Cleaner erases the removed components in one fill: on random speckle, filling a set of outer
// contours together gives exactly what filling them one by one gives.
TEST(Cleanup, RemovingComponentsTogetherEqualsOneByOne) {
  cv::RNG rng(11);
  for (int trial = 0; trial < 8; ++trial) {
    cv::Mat mask(180, 320, CV_8UC1);
    rng.fill(mask, cv::RNG::UNIFORM, 0, 1000);
    mask = mask < 20 + 10 * trial;  // 2 % .. 9 % speckle, many touching blobs
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::Mat::ones(2, 2, CV_8UC1));
    std::vector<std::vector<cv::Point>> contours, chosen;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::Mat one_by_one = mask.clone(), together = mask.clone();
    for (size_t i = 0; i < contours.size(); ++i)
      if (rng.uniform(0, 3) == 0) {
        cv::drawContours(one_by_one, contours, int(i), cv::Scalar(0), cv::FILLED, cv::LINE_8);
        chosen.push_back(contours[i]);
      }
    ASSERT_FALSE(chosen.empty());
    cv::drawContours(together, chosen, -1, cv::Scalar(0), cv::FILLED, cv::LINE_8);
    ASSERT_EQ(cv::countNonZero(one_by_one != together), 0) << "trial " << trial;
  }
}

// The box Cleaner reports (the union of the kept components' boxes) is the final mask's.
TEST(Cleanup, ReportedBoxIsTheMasksBox) {
  cv::RNG rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    Scene s = body();
    cv::Mat speckle(kProc, CV_8UC1);
    rng.fill(speckle, cv::RNG::UNIFORM, 0, 1000);
    s.fg.setTo(255, speckle < 5 + 5 * trial);
    for (int b = 0; b < 6; ++b)
      s.blob({rng.uniform(20, 620), rng.uniform(20, 340)}, rng.uniform(2, 12), rng.uniform(0, 2) ? 230 : 30);
    auto rep = Cleaner(Config{}).run(s.fg, s.image, {}, {});
    EXPECT_EQ(rep.bbox, cv::boundingRect(s.fg)) << "trial " << trial;
  }
}

// The bubble ring is water only: it stops at the model's first row, so bright air just above
// the surface does not hide a bubble just below it (and the air need not be decoded).
TEST(Cleanup, BubbleRingStopsAtTheSurface) {
  const int top = 120;
  Scene s = body();
  s.image.rowRange(0, top).setTo(255);  // bright air / surface glare above the line
  s.blob({100, top + 7}, 6, 140);       // a faint bubble just under the line (water is 120)
  cv::Mat with_top = s.fg.clone(), whole = s.fg.clone();
  auto r = Cleaner(Config{}).run(with_top, s.image, {}, {}, top);
  EXPECT_EQ(r.removed_bubbles, 1);
  EXPECT_FALSE(set_at(with_top, {100, top + 7}));
  // (counting the air as its surroundings, as a ring from row 0 does, the bubble looks dark)
  auto r0 = Cleaner(Config{}).run(whole, s.image, {}, {}, 0);
  EXPECT_EQ(r0.removed_bubbles, 0);
}

// The morphology runs in the foreground's box grown by the margin, not the whole mask: with the
// component rules off, the result equals opening and closing the whole mask, for foreground
// anywhere (touching the image's edges too) and any radii.
TEST(Cleanup, WorkingInTheForegroundsBoxEqualsTheWholeMask) {
  cv::RNG rng(17);
  for (int radii = 0; radii < 3; ++radii) {
    Config cfg = with_radii(radii);
    cfg.min_area_fraction = 0.0;
    cfg.remove_bubbles = false;
    cfg.keep_largest_only = false;
    for (int trial = 0; trial < 12; ++trial) {
      cv::Mat fg(kProc, CV_8UC1, cv::Scalar(0));
      const int w = rng.uniform(20, 300), h = rng.uniform(20, 200);
      const int x = trial % 3 == 0 ? 0 : rng.uniform(0, kProc.width - w);  // at the left edge, or not
      const int y = trial % 4 == 1 ? kProc.height - h : rng.uniform(0, kProc.height - h);
      cv::Mat noise(h, w, CV_8UC1);
      rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
      fg(cv::Rect(x, y, w, h)).setTo(255, noise > 180);
      cv::Mat expect = fg.clone();
      if (cfg.open_radius > 0)
        cv::morphologyEx(expect, expect, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE,
                         cv::Size(2 * cfg.open_radius + 1, 2 * cfg.open_radius + 1)));
      cv::morphologyEx(expect, expect, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE,
                       cv::Size(2 * cfg.close_radius + 1, 2 * cfg.close_radius + 1)));
      cv::Mat image(kProc, CV_8UC1, cv::Scalar(120));
      auto rep = Cleaner(cfg).run(fg, image, {}, {});
      EXPECT_EQ(cv::countNonZero(fg != expect), 0) << "radii " << radii << " trial " << trial;
      EXPECT_EQ(rep.bbox, cv::boundingRect(expect));
    }
  }
  cv::Mat empty(kProc, CV_8UC1, cv::Scalar(0));
  cv::Mat image(kProc, CV_8UC1, cv::Scalar(120));
  auto rep = Cleaner(Config{}).run(empty, image, {}, {});
  EXPECT_EQ(rep.components, 0);
  EXPECT_EQ(rep.fg_fraction, 0.0);
  EXPECT_TRUE(rep.bbox.empty());
}
