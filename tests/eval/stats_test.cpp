// Tests of the sweep-report statistics against closed forms, exact sums, published and hand-counted values.
#include "eval/stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "common/check.h"

using namespace grasp::eval::stats;

namespace {

constexpr double kZ95 = 1.959963984540054;

// Wilson's interval as he defined it: the p with (phat - p)^2 = z^2 p (1 - p) / n, the two roots of
// (1 + z^2/n) p^2 - (2 phat + z^2/n) p + phat^2 = 0 by the quadratic formula.
Interval wilson_roots(int k, int n, double z) {
  const double ph = double(k) / n, a = 1 + z * z / n, b = -(2 * ph + z * z / n), c = ph * ph;
  const double root = std::sqrt(b * b - 4 * a * c);
  return {(-b - root) / (2 * a), (-b + root) / (2 * a)};
}

// Binomial coefficients from Pascal's triangle, exact in uint64 for n <= 60.
std::vector<std::vector<uint64_t>> pascal(int n_max) {
  std::vector<std::vector<uint64_t>> c(n_max + 1);
  for (int n = 0; n <= n_max; ++n) {
    c[n].assign(n + 1, 1);
    for (int i = 1; i < n; ++i) c[n][i] = c[n - 1][i - 1] + c[n - 1][i];
  }
  return c;
}

// P(X <= k), X ~ Binomial(n, p), as a sum of C(n, i) p^i (1 - p)^(n - i) with exact coefficients.
double cdf_by_terms(int k, int n, double p, const std::vector<std::vector<uint64_t>>& c) {
  double s = 0;
  for (int i = 0; i <= k; ++i) s += double(c[n][i]) * std::pow(p, i) * std::pow(1 - p, n - i);
  return s;
}

// Uniform double in [0, 1) from the top 53 bits: the same stream on every standard library.
double unit(std::mt19937_64& g) { return double(g() >> 11) * 0x1.0p-53; }

// `clusters` images, each with 1 to 3 paired outcomes; A hits with probability pa, B with pb, independently.
std::vector<PairedOutcome> synthetic(int clusters, double pa, double pb, std::mt19937_64& g) {
  std::vector<PairedOutcome> out;
  for (int c = 0; c < clusters; ++c)
    for (int j = 0, n = 1 + int(g() % 3); j < n; ++j)
      out.push_back({"img" + std::to_string(c), unit(g) < pa, unit(g) < pb});  // braced: drawn left to right
  return out;
}

double accuracy_difference(const std::vector<PairedOutcome>& pairs) {
  double d = 0;
  for (const auto& o : pairs) d += double(o.a) - double(o.b);
  return d / double(pairs.size());
}

}  // namespace

TEST(StatsWilson, MatchesTheRootsOfWilsonsQuadratic) {
  for (int n : {1, 2, 5, 10, 29, 100, 263, 1000})
    for (int k : {0, 1, n / 3, n / 2, n - 1, n}) {
      if (k < 0 || k > n) continue;
      for (double z : {1.0, kZ95, 2.5758293035489}) {
        const Interval got = wilson(k, n, z), want = wilson_roots(k, n, z);
        EXPECT_NEAR(got.lo, want.lo, 1e-12) << k << "/" << n << " z " << z;
        EXPECT_NEAR(got.hi, want.hi, 1e-12) << k << "/" << n << " z " << z;
        // The score statistic is exactly z at each bound: the interval inverts the score test.
        for (double b : {got.lo, got.hi})
          EXPECT_NEAR(n * (double(k) / n - b) * (double(k) / n - b), z * z * b * (1 - b), 1e-9) << k << "/" << n;
      }
    }
}

TEST(StatsWilson, EndsAtZeroAndOneForNoneAndAllSuccesses) {
  for (int n : {1, 7, 50}) {
    EXPECT_NEAR(wilson(0, n).lo, 0.0, 1e-15) << n;
    EXPECT_GT(wilson(0, n).hi, 0.0) << n;
    EXPECT_NEAR(wilson(n, n).hi, 1.0, 1e-15) << n;
    EXPECT_LT(wilson(n, n).lo, 1.0) << n;
  }
}

// Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (score interval without continuity correction).
TEST(StatsWilson, MatchesNewcombe1998TableI) {
  struct Case {
    int k, n;
    double lo, hi;
  };
  for (const Case& c : {Case{81, 263, 0.2553, 0.3662}, Case{15, 148, 0.0624, 0.1605}, Case{0, 10, 0.0, 0.2775},
                        Case{1, 29, 0.0061, 0.1718}}) {
    const Interval w = wilson(c.k, c.n);
    EXPECT_NEAR(w.lo, c.lo, 1e-4) << c.k << "/" << c.n;
    EXPECT_NEAR(w.hi, c.hi, 1e-4) << c.k << "/" << c.n;
  }
}

TEST(StatsBinomial, CdfEqualsTheSumOfExactTerms) {
  const auto c = pascal(60);
  for (int n : {1, 2, 5, 13, 30, 60})
    for (double p : {0.01, 0.2, 0.5, 0.77, 0.99})
      for (int k = 0; k <= n; ++k)
        EXPECT_NEAR(binomial_cdf(k, n, p), cdf_by_terms(k, n, p, c), 1e-13) << k << " " << n << " " << p;
}

TEST(StatsBinomial, CdfForLargeNMatchesTheTermRecursion) {
  // pmf(i + 1) = pmf(i) (n - i) / (i + 1) * p / (1 - p) from pmf(0) = (1 - p)^n (no underflow at n = 1000, p = 0.3).
  const int n = 1000;
  const double p = 0.3;
  double pmf = std::pow(1 - p, n), cdf = 0;
  for (int k = 0; k <= n; ++k) {
    cdf += pmf;
    if (k % 37 == 0 || (k >= 280 && k <= 320)) {
      EXPECT_NEAR(binomial_cdf(k, n, p), cdf, 1e-10) << k;
    }
    pmf *= double(n - k) / (k + 1) * p / (1 - p);
  }
  // n = 3000 at p = 0.5: P(X <= 1499) = P(X >= 1501), so the cdf at 1499 and 1500 sum to 1.
  EXPECT_NEAR(binomial_cdf(1499, 3000, 0.5) + binomial_cdf(1500, 3000, 0.5), 1.0, 1e-9);
  EXPECT_NEAR(binomial_cdf(1500, 3000, 0.5) - binomial_cdf(1499, 3000, 0.5), 0.0145653, 1e-6);  // ~1/sqrt(1500 pi)
}

TEST(StatsBinomial, CdfEdges) {
  EXPECT_EQ(binomial_cdf(-1, 10, 0.3), 0.0);
  EXPECT_EQ(binomial_cdf(10, 10, 0.3), 1.0);
  EXPECT_EQ(binomial_cdf(0, 10, 0.0), 1.0);
  EXPECT_EQ(binomial_cdf(9, 10, 1.0), 0.0);
  EXPECT_NEAR(binomial_cdf(0, 10, 0.3), std::pow(0.7, 10), 1e-15);
  EXPECT_NEAR(binomial_cdf(9, 10, 0.3), 1 - std::pow(0.3, 10), 1e-13);
}

TEST(StatsBinomial, TwoSidedKnownValues) {
  EXPECT_NEAR(binomial_two_sided_p(0, 5), 0.0625, 1e-15);
  EXPECT_NEAR(binomial_two_sided_p(5, 5), 0.0625, 1e-15);
  EXPECT_NEAR(binomial_two_sided_p(1, 10), 0.021484375, 1e-15);  // 2 * (1 + 10) / 1024
  EXPECT_NEAR(binomial_two_sided_p(2, 20), 422.0 / 1048576, 1e-15);  // 2 * (1 + 20 + 190) / 2^20
  EXPECT_NEAR(binomial_two_sided_p(5, 10), 1.0, 1e-15);
  EXPECT_NEAR(binomial_two_sided_p(3, 7), 1.0, 1e-15);  // 2 * 0.5, at the cap
  EXPECT_NEAR(binomial_two_sided_p(50, 100), 1.0, 1e-15);
  EXPECT_EQ(binomial_two_sided_p(0, 0), 1.0);
  EXPECT_NEAR(binomial_two_sided_p(0, 60), std::ldexp(2.0, -60), 1e-30);  // no 1 - cdf cancellation
}

TEST(StatsBinomial, TwoSidedIsSymmetricAndTwiceTheSmallerTail) {
  const auto c = pascal(40);
  for (int n = 1; n <= 40; ++n)
    for (int k = 0; k <= n; ++k) {
      const double lower = cdf_by_terms(k, n, 0.5, c), upper = 1 - (k > 0 ? cdf_by_terms(k - 1, n, 0.5, c) : 0.0);
      EXPECT_NEAR(binomial_two_sided_p(k, n), std::min(1.0, 2 * std::min(lower, upper)), 1e-12) << k << "/" << n;
      EXPECT_EQ(binomial_two_sided_p(k, n), binomial_two_sided_p(n - k, n)) << k << "/" << n;
    }
}

TEST(StatsMcNemar, AllAgreeHasNoDiscordantPairs) {
  const McNemar r = mcnemar_exact({true, true, false, false, true}, {true, true, false, false, true});
  EXPECT_EQ(r.a_only, 0);
  EXPECT_EQ(r.b_only, 0);
  EXPECT_EQ(r.p, 1.0);
}

TEST(StatsMcNemar, OneDiscordantPairIsNoEvidence) {
  const McNemar r = mcnemar_exact({true, false, true}, {true, false, false});
  EXPECT_EQ(r.a_only, 1);
  EXPECT_EQ(r.b_only, 0);
  EXPECT_NEAR(r.p, 1.0, 1e-15);
}

TEST(StatsMcNemar, SixToNoneDiscordant) {
  const std::vector<bool> a = {false, false, false, false, false, false, true, false};
  const std::vector<bool> b = {true, true, true, true, true, true, true, false};
  const McNemar r = mcnemar_exact(a, b);
  EXPECT_EQ(r.a_only, 0);
  EXPECT_EQ(r.b_only, 6);
  EXPECT_NEAR(r.p, 2.0 / 64, 1e-15);
}

TEST(StatsMcNemar, MixedCaseCountedByHand) {
  // item:   0  1  2  3  4  5  6  7  8  9 10 11 12 13
  // A:      1  0  0  1  0  0  1  0  0  0  1  0  0  1
  // B:      1  1  1  1  1  1  0  1  1  0  1  1  0  1
  // A only: item 6 (1). B only: items 1 2 4 5 7 8 11 (7). Agree: 0 3 9 10 12 13 (6).
  // p = 2 * P(X <= 1 | n = 8) = 2 * (1 + 8) / 256.
  const std::vector<bool> a = {1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1};
  const std::vector<bool> b = {1, 1, 1, 1, 1, 1, 0, 1, 1, 0, 1, 1, 0, 1};
  const McNemar r = mcnemar_exact(a, b);
  EXPECT_EQ(r.a_only, 1);
  EXPECT_EQ(r.b_only, 7);
  EXPECT_NEAR(r.p, 18.0 / 256, 1e-15);
  const McNemar swapped = mcnemar_exact(b, a);
  EXPECT_EQ(swapped.a_only, 7);
  EXPECT_EQ(swapped.b_only, 1);
  EXPECT_EQ(swapped.p, r.p);
}

TEST(StatsHolm, WorkedExample) {
  // Sorted: 0.005 * 4 = 0.02, 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> raised to 0.06.
  const std::vector<double> adj = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adj.size(), 4u);
  const std::vector<double> want = {0.03, 0.06, 0.06, 0.02};
  for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(adj[i], want[i], 1e-15) << i;
  EXPECT_TRUE(holm_adjust({}).empty());
  EXPECT_NEAR(holm_adjust({0.2})[0], 0.2, 1e-15);
}

TEST(StatsHolm, CappedAtOne) {
  const std::vector<double> adj = holm_adjust({0.4, 0.9, 0.7});  // 1.2, 1.4 and 0.9 before the cap and the max
  for (double v : adj) EXPECT_EQ(v, 1.0);
}

TEST(StatsHolm, MonotoneAndEqualToTheStepDownDefinition) {
  std::mt19937_64 g(7);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<double> p(1 + g() % 12);
    for (double& v : p) v = std::pow(unit(g), 3);  // many small ones
    const std::vector<double> adj = holm_adjust(p);
    std::vector<double> sorted = p;
    std::sort(sorted.begin(), sorted.end());
    const size_t m = p.size();
    for (size_t i = 0; i < m; ++i) {
      // The definition, O(m^2): the largest step-down term among the p-values no larger than p_i.
      const size_t rank = size_t(std::upper_bound(sorted.begin(), sorted.end(), p[i]) - sorted.begin()) - 1;
      double want = 0;
      for (size_t j = 0; j <= rank; ++j) want = std::max(want, std::min(1.0, double(m - j) * sorted[j]));
      EXPECT_NEAR(adj[i], want, 1e-15) << trial << " " << i;
      EXPECT_GE(adj[i], p[i]);
      EXPECT_LE(adj[i], 1.0);
      for (size_t j = 0; j < m; ++j)
        if (p[i] <= p[j]) {
          EXPECT_LE(adj[i], adj[j]) << trial << " " << i << " " << j;
        }
    }
  }
}

TEST(StatsBootstrap, DeterministicForASeed) {
  std::mt19937_64 g(11);
  const std::vector<PairedOutcome> pairs = synthetic(100, 0.7, 0.5, g);
  const Interval first = bootstrap_difference(pairs, 500, 42), again = bootstrap_difference(pairs, 500, 42);
  EXPECT_EQ(first.lo, again.lo);
  EXPECT_EQ(first.hi, again.hi);
  const Interval other = bootstrap_difference(pairs, 500, 43);
  EXPECT_TRUE(other.lo != first.lo || other.hi != first.hi);
  const double d = accuracy_difference(pairs);
  EXPECT_LT(first.lo, d);
  EXPECT_GT(first.hi, d);
}

TEST(StatsBootstrap, CoversTheTrueDifference) {
  // 200 replicate test sets of 200 images; the true accuracy difference is 0.7 - 0.5 = 0.2.
  // The width is also compared with the normal one, 2 z sd(a - b) / sqrt(pairs), var(a - b) = 0.21 + 0.25: the
  // coverage band alone would pass a 90 % interval.
  std::mt19937_64 g(2024);
  int covered = 0;
  double width_ratio = 0;
  const int replicates = 200;
  for (int r = 0; r < replicates; ++r) {
    const std::vector<PairedOutcome> pairs = synthetic(200, 0.7, 0.5, g);
    const Interval ci = bootstrap_difference(pairs, 500, 1000 + r);
    covered += ci.lo <= 0.2 && 0.2 <= ci.hi;
    width_ratio += (ci.hi - ci.lo) / (2 * kZ95 * std::sqrt(0.46 / double(pairs.size()))) / replicates;
  }
  EXPECT_GE(covered, int(0.88 * replicates));
  EXPECT_LE(covered, int(0.99 * replicates));
  EXPECT_NEAR(width_ratio, 1.0, 0.07);
}

TEST(StatsBootstrap, ResamplesClustersWhole) {
  // Each image has one pair A-only and one B-only: its difference is 0, so every cluster resample gives 0.
  // Resampled as separate pairs the same outcomes give differences of about +-0.11 (sd).
  std::vector<PairedOutcome> shared, separate;
  for (int c = 0; c < 40; ++c) {
    const std::string id = "img" + std::to_string(c);
    shared.push_back({id, true, false});
    shared.push_back({id, false, true});
    separate.push_back({id + "a", true, false});
    separate.push_back({id + "b", false, true});
  }
  const Interval s = bootstrap_difference(shared, 500, 5), p = bootstrap_difference(separate, 500, 5);
  EXPECT_NEAR(s.lo, 0.0, 1e-15);
  EXPECT_NEAR(s.hi, 0.0, 1e-15);
  EXPECT_GT(p.hi - p.lo, 0.3);
  // One cluster holding everything: every resample is the data itself.
  std::mt19937_64 g(3);
  std::vector<PairedOutcome> one = synthetic(30, 0.6, 0.4, g);
  for (auto& o : one) o.cluster = "only";
  const Interval w = bootstrap_difference(one, 200, 9);
  EXPECT_NEAR(w.lo, accuracy_difference(one), 1e-15);
  EXPECT_NEAR(w.hi, accuracy_difference(one), 1e-15);
}

TEST(StatsSummary, MeanAndSampleSd) {
  EXPECT_DOUBLE_EQ(mean({2, 4, 4, 4, 5, 5, 7, 9}), 5.0);
  EXPECT_DOUBLE_EQ(sample_sd({2, 4, 4, 4, 5, 5, 7, 9}), std::sqrt(32.0 / 7));
  EXPECT_DOUBLE_EQ(mean({1, 2}), 1.5);
  EXPECT_DOUBLE_EQ(sample_sd({1, 2}), std::sqrt(0.5));
  EXPECT_DOUBLE_EQ(sample_sd({3, 3, 3}), 0.0);
  EXPECT_DOUBLE_EQ(mean({0.25}), 0.25);
  EXPECT_TRUE(std::isnan(sample_sd({0.25})));
  EXPECT_TRUE(std::isnan(sample_sd({})));
}

TEST(StatsBadInput, Throws) {
  EXPECT_THROW(mcnemar_exact({true, false}, {true}), grasp::Error);
  EXPECT_THROW(wilson(6, 5), grasp::Error);
  EXPECT_THROW(wilson(-1, 5), grasp::Error);
  EXPECT_THROW(wilson(0, 0), grasp::Error);
  EXPECT_THROW(wilson(0, -3), grasp::Error);
  EXPECT_THROW(binomial_two_sided_p(6, 5), grasp::Error);
  EXPECT_THROW(binomial_two_sided_p(-1, 5), grasp::Error);
  EXPECT_THROW(binomial_cdf(1, -1, 0.5), grasp::Error);
  EXPECT_THROW(binomial_cdf(1, 5, 1.5), grasp::Error);
  EXPECT_THROW(holm_adjust({0.1, 1.2}), grasp::Error);
  EXPECT_THROW(holm_adjust({0.1, std::nan("")}), grasp::Error);
  const std::vector<PairedOutcome> pairs = {{"x", true, false}, {"y", false, false}};
  EXPECT_THROW(bootstrap_difference(pairs, 99, 1), grasp::Error);
  EXPECT_THROW(bootstrap_difference({}, 500, 1), grasp::Error);
  EXPECT_THROW(bootstrap_difference(pairs, 500, 1, 1.0), grasp::Error);
  EXPECT_THROW(mean({}), grasp::Error);
}
