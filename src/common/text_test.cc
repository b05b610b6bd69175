#include "swarmpc/common/text.h"

#include <gtest/gtest.h>

namespace swarmpc {
namespace {

TEST(TextTest, EditDistanceCountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(EditDistance("", ""), 0);
  EXPECT_EQ(EditDistance("run", "run"), 0);
  EXPECT_EQ(EditDistance("rnu", "run"), 2);  // a transposition is two edits
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(EditDistance("", "abc"), 3);
  EXPECT_EQ(EditDistance("durration", "duration"), 1);
}

TEST(TextTest, NearestNameTakesTheFirstOfTheClosestWithinTheLimit) {
  const std::vector<std::string> names = {"run", "report", "scenarios", "validate"};
  EXPECT_EQ(NearestName("rnu", names, 3), "run");
  EXPECT_EQ(NearestName("reprot", names, 3), "report");
  EXPECT_EQ(NearestName("frobnicate", names, 3), "");
  EXPECT_EQ(NearestName("x", {}, 3), "");
  EXPECT_EQ(NearestName("ab", {"ax", "xb"}, 1), "ax");  // ties: the first
}

}  // namespace
}  // namespace swarmpc
