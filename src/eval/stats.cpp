// Small-sample statistics for the split-ratio sweep report: intervals, exact tests, Holm, cluster bootstrap.
#include "eval/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <unordered_map>

#include "common/check.h"

namespace grasp::eval::stats {

namespace {

// Uniform index in [0, bound): rejection of the top remainder keeps it unbiased, and unlike
// std::uniform_int_distribution it yields the same sequence on every standard library.
uint64_t uniform_index(std::mt19937_64& gen, uint64_t bound) {
  const uint64_t reject_below = (0 - bound) % bound;  // 2^64 mod bound
  for (;;) {
    const uint64_t x = gen();
    if (x >= reject_below) return x % bound;
  }
}

// Quantile q of sorted values, linear between order statistics (numpy's default).
double quantile_sorted(const std::vector<double>& s, double q) {
  const double pos = q * double(s.size() - 1);
  const size_t i = size_t(pos);
  if (i + 1 >= s.size()) return s.back();
  return s[i] + (pos - double(i)) * (s[i + 1] - s[i]);
}

// Hits of A and B and the number of outcomes in one cluster.
struct ClusterCounts {
  int a = 0, b = 0, n = 0;
};

// Clusters in order of first appearance, so the draws do not depend on hashing.
std::vector<ClusterCounts> group_by_cluster(const std::vector<PairedOutcome>& pairs) {
  std::unordered_map<std::string, size_t> index;
  std::vector<ClusterCounts> clusters;
  for (const auto& o : pairs) {
    const auto [it, added] = index.try_emplace(o.cluster, clusters.size());
    if (added) clusters.emplace_back();
    ClusterCounts& c = clusters[it->second];
    c.a += o.a;
    c.b += o.b;
    ++c.n;
  }
  return clusters;
}

}  // namespace

Interval wilson(int k, int n, double z) {
  GRASP_CHECK(n > 0 && k >= 0 && k <= n, "wilson: expected 0 <= k <= n and n > 0, got k = ", k, ", n = ", n);
  const double p = double(k) / n, z2 = z * z;
  const double denom = 1 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};  // rounding at k = 0 or n
}

double binomial_cdf(int k, int n, double p) {
  GRASP_CHECK(n >= 0 && p >= 0 && p <= 1, "binomial_cdf: expected n >= 0 and 0 <= p <= 1, got n = ", n, ", p = ", p);
  if (k < 0) return 0;
  if (k >= n) return 1;
  if (p == 0) return 1;
  if (p == 1) return 0;  // k < n here
  // Terms in log space: p^i and binomial coefficients over- and underflow separately for large n.
  const double log_p = std::log(p), log_q = std::log1p(-p), log_n_fact = std::lgamma(n + 1.0);
  double sum = 0;
  for (int i = 0; i <= k; ++i)
    sum += std::exp(log_n_fact - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) + i * log_p + (n - i) * log_q);
  return std::min(1.0, sum);
}

double binomial_two_sided_p(int k, int n) {
  GRASP_CHECK(n >= 0 && k >= 0 && k <= n, "binomial_two_sided_p: expected 0 <= k <= n, got k = ", k, ", n = ", n);
  if (n == 0) return 1;
  // At p = 0.5, P(X >= k) = P(X <= n - k): both tails are lower tails, with no 1 - cdf cancellation.
  return std::min(1.0, 2 * binomial_cdf(std::min(k, n - k), n, 0.5));
}

McNemar mcnemar_exact(const std::vector<bool>& a, const std::vector<bool>& b) {
  GRASP_CHECK(a.size() == b.size(), "mcnemar_exact: paired outcomes of different sizes, ", a.size(), " and ", b.size());
  McNemar r;
  for (size_t i = 0; i < a.size(); ++i) {
    r.a_only += a[i] && !b[i];
    r.b_only += !a[i] && b[i];
  }
  // Concordant pairs carry no information on which method is better: the test is on the discordant ones.
  r.p = binomial_two_sided_p(r.a_only, r.a_only + r.b_only);
  return r;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  for (double v : p) GRASP_CHECK(v >= 0 && v <= 1, "holm_adjust: expected p-values in [0, 1], got ", v);
  const size_t m = p.size();
  std::vector<size_t> order(m);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  std::vector<double> adjusted(m);
  double running = 0;  // the running max keeps the adjusted values in the order of the raw ones
  for (size_t rank = 0; rank < m; ++rank) {
    running = std::max(running, std::min(1.0, double(m - rank) * p[order[rank]]));
    adjusted[order[rank]] = running;
  }
  return adjusted;
}

Interval bootstrap_difference(const std::vector<PairedOutcome>& pairs, int resamples, uint64_t seed, double level) {
  GRASP_CHECK(!pairs.empty(), "bootstrap_difference: no paired outcomes");
  GRASP_CHECK(resamples >= 100, "bootstrap_difference: expected at least 100 resamples, got ", resamples);
  GRASP_CHECK(level > 0 && level < 1, "bootstrap_difference: expected a level in (0, 1), got ", level);
  const std::vector<ClusterCounts> clusters = group_by_cluster(pairs);
  std::mt19937_64 gen(seed);
  std::vector<double> diffs(resamples);
  for (double& d : diffs) {
    long hits_a = 0, hits_b = 0, n = 0;
    for (size_t draw = 0; draw < clusters.size(); ++draw) {
      const ClusterCounts& c = clusters[uniform_index(gen, clusters.size())];
      hits_a += c.a;
      hits_b += c.b;
      n += c.n;
    }
    d = double(hits_a - hits_b) / double(n);
  }
  std::sort(diffs.begin(), diffs.end());
  return {quantile_sorted(diffs, (1 - level) / 2), quantile_sorted(diffs, (1 + level) / 2)};
}

double mean(const std::vector<double>& v) {
  GRASP_CHECK(!v.empty(), "mean: no values");
  return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

double sample_sd(const std::vector<double>& v) {
  if (v.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double mu = mean(v);
  double ss = 0;  // two passes: no cancellation of sum(x^2) - n mu^2
  for (double x : v) ss += (x - mu) * (x - mu);
  return std::sqrt(ss / double(v.size() - 1));
}

}  // namespace grasp::eval::stats
