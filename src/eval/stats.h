// Small-sample statistics for the split-ratio sweep report: intervals, exact tests, Holm, cluster bootstrap.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace grasp::eval::stats {

struct Interval {
  double lo = 0, hi = 0;
};

// Wilson score interval for k successes out of n (n > 0, 0 <= k <= n); z = 1.959963984540054 gives 95 %.
Interval wilson(int k, int n, double z = 1.959963984540054);

// P(X <= k) for X ~ Binomial(n, p), summed in log space (exact to rounding for n up to a few thousand).
// Defined for every k: 0 below 0, 1 from n on.
double binomial_cdf(int k, int n, double p);

// Exact two-sided binomial test at p = 0.5 of k successes in n trials: 2 * min(P(X <= k), P(X >= k)),
// capped at 1; n = 0 gives 1.
double binomial_two_sided_p(int k, int n);

// Exact McNemar test on paired binary outcomes of methods A and B on the same items.
struct McNemar {
  int a_only = 0;  // A right, B wrong
  int b_only = 0;  // B right, A wrong
  double p = 1;
};
McNemar mcnemar_exact(const std::vector<bool>& a, const std::vector<bool>& b);  // sizes must match

// Holm-Bonferroni adjusted p-values in the input order: step-down over the sorted p-values, the running
// max of min(1, (m - rank) * p_(rank)) with rank from 0. Significant at alpha when adjusted <= alpha.
std::vector<double> holm_adjust(const std::vector<double>& p);

// One paired outcome: its cluster (a test image id; the bootstrap resamples clusters) and A's and B's hit.
struct PairedOutcome {
  std::string cluster;
  bool a = false;
  bool b = false;
};

// Percentile bootstrap interval (at `level`) of mean(a) - mean(b), resampling clusters with replacement:
// a drawn cluster brings all its outcomes, the difference is over the pooled outcomes of the resample.
// Deterministic for a seed on every standard library. resamples >= 100, pairs non-empty.
Interval bootstrap_difference(const std::vector<PairedOutcome>& pairs, int resamples, uint64_t seed,
                              double level = 0.95);

// Mean (of a non-empty vector) and sample standard deviation (n - 1); sd of fewer than 2 values is NaN.
double mean(const std::vector<double>& v);
double sample_sd(const std::vector<double>& v);

}  // namespace grasp::eval::stats
