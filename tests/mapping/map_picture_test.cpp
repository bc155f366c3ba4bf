// The map picture's furniture: the scale bar is as long as the round length it names, the time
// strip adds one panel per series under the picture and leaves the picture as it was, and the
// legend and north arrow draw where they are put and nowhere else.

#include "autopilot/mapping/map_picture.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace autopilot::mapping::picture {
namespace {

const cv::Scalar kPaper(245, 245, 245);

// Columns of `row` darker than 100 in every channel.
int DarkColumns(const cv::Mat& img, int row) {
  int n = 0;
  for (int c = 0; c < img.cols; ++c) {
    const cv::Vec3b p = img.at<cv::Vec3b>(row, c);
    n += p[0] < 100 && p[1] < 100 && p[2] < 100 ? 1 : 0;
  }
  return n;
}

TEST(MapPictureTest, TheScaleBarIsTheLengthItNames) {
  // 1000 px wide at 10 px/m: a fifth of the width is 20 m, a round length: 200 px.
  cv::Mat img(300, 1000, CV_8UC3, kPaper);
  DrawScaleBar(img, 10.0, cv::Point(990, 290));
  const int bar_row = 290 - 6;
  EXPECT_NEAR(DarkColumns(img, bar_row), 200, 3);
  // 7.3 px/m: a fifth is 27.4 m, rounded down to 20 m: 146 px.
  cv::Mat other(300, 1000, CV_8UC3, kPaper);
  DrawScaleBar(other, 7.3, cv::Point(990, 290));
  EXPECT_NEAR(DarkColumns(other, bar_row), 146, 3);
}

TEST(MapPictureTest, TheTimeStripAddsAPanelPerSeriesUnderThePicture) {
  cv::Mat img(200, 400, CV_8UC3, kPaper);
  cv::circle(img, {100, 100}, 30, cv::Scalar(0, 0, 255), cv::FILLED);
  TimeSeries speed{"speed m/s", cv::Scalar(200, 0, 0), {{0.0, 0.0}, {10.0, 1.0}, {20.0, 0.5}}};
  TimeSeries clearance{"clearance m", cv::Scalar(0, 150, 0), {{0.0, 2.0}, {20.0, 0.3}}};
  const cv::Mat out = WithTimeStrip(img, {speed, clearance}, 70);
  ASSERT_EQ(out.cols, img.cols);
  EXPECT_EQ(out.rows, img.rows + 2 * 70 + 22);
  EXPECT_EQ(cv::norm(out(cv::Rect(0, 0, img.cols, img.rows)), img, cv::NORM_INF), 0.0);
  // Each panel holds its series' colour.
  cv::Mat blue, green;
  cv::inRange(out(cv::Rect(0, 200, 400, 70)), cv::Scalar(150, 0, 0), cv::Scalar(255, 60, 60), blue);
  cv::inRange(out(cv::Rect(0, 270, 400, 70)), cv::Scalar(0, 100, 0), cv::Scalar(60, 200, 60),
              green);
  EXPECT_GT(cv::countNonZero(blue), 100);
  EXPECT_GT(cv::countNonZero(green), 100);
  // Nothing to plot: the picture as it was.
  EXPECT_EQ(WithTimeStrip(img, {}).rows, img.rows);
}

TEST(MapPictureTest, LegendAndNorthArrowDrawWhereTheyArePut) {
  cv::Mat img(400, 600, CV_8UC3, kPaper);
  DrawLegend(img, {{"route", cv::Scalar(200, 120, 0), Mark::kThickLine},
                   {"goal", cv::Scalar(0, 0, 0), Mark::kStar}},
             cv::Point(10, 10));
  DrawNorthArrow(img, cv::Point(590, 10));
  cv::Mat changed;
  cv::absdiff(img, cv::Mat(img.size(), img.type(), kPaper), changed);
  cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(changed(cv::Rect(0, 0, 300, 60))), 200);  // the legend
  EXPECT_GT(cv::countNonZero(changed(cv::Rect(540, 0, 60, 70))), 50);  // the arrow and its N
  EXPECT_EQ(cv::countNonZero(changed(cv::Rect(100, 150, 400, 250))), 0);  // the map is left alone
}

}  // namespace
}  // namespace autopilot::mapping::picture
