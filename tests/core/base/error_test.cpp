#include "core/base/error.h"

#include <gtest/gtest.h>

TEST(Error, CarriesItsMessage) {
  try {
    throw panoman::Error("template not found");
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "template not found");
  }
}
