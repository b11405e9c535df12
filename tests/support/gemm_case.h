// A GEMM test case (shape, A's layout, accumulate) and its random operands with padded strides,
// shared by the sgemm and bgemm tests.
#pragma once
#include <cstddef>
#include <random>
#include <vector>

namespace grasp::testing {

struct GemmCase {
  int M, N, P;
  bool a_transposed, accumulate;
};

// A [M, P] (or its transpose), B [P, ldb] and C [M, ldc] uniform in [-1, 1); rows padded past N so
// that the strides are honoured; A(i, p) = a[i * a_i + p * a_p].
struct GemmOperands {
  int ldb, ldc;
  ptrdiff_t a_i, a_p;
  std::vector<float> a, b, c;
};

inline GemmOperands random_gemm_operands(const GemmCase& cs, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  GemmOperands o;
  o.ldb = cs.N + 3;
  o.ldc = cs.N + 5;
  o.a_i = cs.a_transposed ? 1 : cs.P;
  o.a_p = cs.a_transposed ? cs.M : 1;
  o.a.resize(size_t(cs.M) * cs.P);
  o.b.resize(size_t(cs.P) * o.ldb);
  o.c.resize(size_t(cs.M) * o.ldc);
  for (auto* v : {&o.a, &o.b, &o.c})
    for (auto& e : *v) e = u(rng);
  return o;
}

}  // namespace grasp::testing
