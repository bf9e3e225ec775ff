// What componentCurve accepts, checked on a dataset's sample counts alone (the curve itself runs
// end to end in tests/app/curve_cli_test.cpp).
#include "core/model/component_curve.h"

#include <gtest/gtest.h>

#include "core/model/model.h"
#include "tests/support/files.h"

namespace {

using panoman::checkComponentCurve;
using panoman::CurveOptions;
using panoman::Dataset;
using panoman::testfiles::expectError;

/// A dataset header: names and sample counts, no meshes (all checkComponentCurve reads).
Dataset counts(int body, int face, int hand) {
  Dataset d;
  d.dir = "/data/set";
  const int n[3] = {body, face, hand};
  for (int g = 0; g < 3; ++g) {
    d.subsets[static_cast<std::size_t>(g)].name = panoman::kDatasetSubsets[g];
    d.subsets[static_cast<std::size_t>(g)].samples = n[g];
  }
  return d;
}

}  // namespace

TEST(ComponentCurve, AcceptsIncreasingCountsUpToTheFrames) {
  const Dataset d = counts(3000, 2000, 30);
  CurveOptions o;
  EXPECT_NO_THROW(checkComponentCurve(d, panoman::kGroupBody, {50, 100, 600}, o));
  // 30 samples: 3 held out, 27 frames.
  EXPECT_NO_THROW(checkComponentCurve(d, panoman::kGroupHand, {27}, o));
  expectError([&] { checkComponentCurve(d, panoman::kGroupHand, {28}, o); },
              {"/data/set/hand", "28 components", "27 frames", "3 held out"});
  o.maxFrames = 400;
  expectError(
      [&] {
        checkComponentCurve(d, panoman::kGroupBody, {50, 401}, o);
      },
      {"/data/set/body", "401 components", "400 frames"});
}

TEST(ComponentCurve, RejectsBadCountsGroupsAndOptions) {
  const Dataset d = counts(3000, 2, 30);
  const CurveOptions o;
  expectError([&] { checkComponentCurve(d, panoman::kGroupBody, {}, o); },
              {"/data/set/body", "no component counts"});
  expectError(
      [&] {
        checkComponentCurve(d, panoman::kGroupBody, {-1, 5}, o);
      },
      {"/data/set/body", "-1 is not positive"});
  expectError(
      [&] {
        checkComponentCurve(d, panoman::kGroupBody, {5, 5}, o);
      },
      {"/data/set/body", "must increase"});
  expectError([&] { checkComponentCurve(d, panoman::kGroupFace, {1}, o); },
              {"/data/set/face", "2 samples are too few"});
  expectError([&] { checkComponentCurve(d, 3, {1}, o); }, {"/data/set", "no group 3"});
  CurveOptions bad;
  bad.threads = 0;
  expectError([&] { checkComponentCurve(d, panoman::kGroupBody, {5}, bad); },
              {"/data/set/body", "threads 0"});
}
