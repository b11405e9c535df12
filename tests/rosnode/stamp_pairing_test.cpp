// StampPairer: colour/depth pairs by nearest stamp within the slop, in time order, bounded buffers.
#include <gtest/gtest.h>

#include <string>

#include "rosnode/stamp_pairing.h"

namespace {

using grasp::rosnode::StampPairer;
using Pairer = StampPairer<std::string, std::string>;

TEST(StampPairing, EqualStampsPairWhicheverArrivesFirst) {
  Pairer p(0.01);
  EXPECT_FALSE(p.add_a(10.0, "c0"));
  const auto pair = p.add_b(10.0, "d0");
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->a, "c0");
  EXPECT_EQ(pair->b, "d0");
  EXPECT_EQ(pair->stamp_a, 10.0);
  EXPECT_EQ(pair->stamp_b, 10.0);
  EXPECT_EQ(p.buffered_a(), 0u);
  EXPECT_EQ(p.buffered_b(), 0u);
  // Depth first this time.
  EXPECT_FALSE(p.add_b(10.1, "d1"));
  const auto second = p.add_a(10.1, "c1");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->a, "c1");
  EXPECT_EQ(second->b, "d1");
}

TEST(StampPairing, StampsFartherApartThanTheSlopDoNotPair) {
  Pairer p(0.010);
  EXPECT_FALSE(p.add_a(5.000, "c"));
  EXPECT_FALSE(p.add_b(5.011, "d_late"));  // 11 ms > 10 ms
  EXPECT_EQ(p.buffered_a(), 1u);
  EXPECT_EQ(p.buffered_b(), 1u);
  const auto pair = p.add_b(5.009, "d_near");  // 9 ms: within
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->b, "d_near");
}

TEST(StampPairing, TheNearestBufferedMessagePairs) {
  Pairer p(0.05);
  EXPECT_FALSE(p.add_b(1.00, "d100"));
  EXPECT_FALSE(p.add_b(1.03, "d103"));
  EXPECT_FALSE(p.add_b(1.06, "d106"));
  const auto pair = p.add_a(1.04, "c104");
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->b, "d103");
  // Everything at or before the pair's newer stamp is forgotten; the later depth waits.
  EXPECT_EQ(p.buffered_b(), 1u);
  const auto next = p.add_a(1.07, "c107");
  ASSERT_TRUE(next);
  EXPECT_EQ(next->b, "d106");
}

TEST(StampPairing, MessagesOlderThanTheLastPairAreDroppedAndNeverReused) {
  Pairer p(0.02);
  p.add_a(2.0, "c2");
  ASSERT_TRUE(p.add_b(2.0, "d2"));
  EXPECT_FALSE(p.add_a(1.99, "late colour"));  // behind the last pair
  EXPECT_FALSE(p.add_b(2.0, "same stamp again"));
  EXPECT_EQ(p.buffered_a(), 0u);
  EXPECT_EQ(p.buffered_b(), 0u);
}

TEST(StampPairing, BuffersKeepOnlyTheNewest) {
  Pairer p(0.001, /*keep=*/3);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(p.add_a(i * 1.0, "c" + std::to_string(i)));
  EXPECT_EQ(p.buffered_a(), 3u);
  EXPECT_FALSE(p.add_b(3.0, "d3"));  // c3 was dropped
  const auto pair = p.add_b(8.0, "d8");
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->a, "c8");
}

TEST(StampPairing, AClockThatJumpsBackStartsAfresh) {
  Pairer p(0.01, 8, /*reset_after_s=*/1.0);
  p.add_a(100.0, "c");
  ASSERT_TRUE(p.add_b(100.0, "d"));
  EXPECT_FALSE(p.add_a(99.5, "c_old"));  // 0.5 s back: a late message, dropped
  EXPECT_FALSE(p.add_a(3.0, "c_bag"));   // 97 s back: a restarted bag, pairing again
  const auto pair = p.add_b(3.0, "d_bag");
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->a, "c_bag");
}

TEST(StampPairing, NonFiniteStampsAreIgnored) {
  Pairer p(0.01);
  EXPECT_FALSE(p.add_a(std::nan(""), "c"));
  EXPECT_EQ(p.buffered_a(), 0u);
}

}  // namespace
