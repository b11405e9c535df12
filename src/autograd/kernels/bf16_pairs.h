// bfloat16 pairs, the operand layout of vdpbf16ps, shared by the bf16 GEMM and the FFT path's bf16 channel products.
#pragma once
#include <immintrin.h>

#include <cstdint>

// GCC's AVX-512 headers self-initialise their "undefined" vectors (`__Y = __Y`), which warns when
// they are inlined into target-attributed functions of a build without -mavx512f.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// Compiled for AVX512_BF16 whatever the rest of the binary targets; called only when cpu_has_bf16().
#define GRASP_BF16_TARGET __attribute__((target("avx512bf16,avx512bw,avx512vl,avx512f")))

namespace grasp::kernels {

// 16 values of r0 and of r1 as 16 bf16 pairs (round to nearest even): dword j = (bf16(r0[j]) in
// the low half, bf16(r1[j]) in the high half).
GRASP_BF16_TARGET inline __m512i interleave_rows(__m512 r0, __m512 r1) {
  // cvtne2ps puts r0 in halfwords 0..15 and r1 in 16..31; the permute interleaves them by column.
  alignas(64) static constexpr uint16_t kPairs[32] = {0, 16, 1, 17, 2,  18, 3,  19, 4,  20, 5,  21, 6,  22, 7,  23,
                                                      8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  return _mm512_permutexvar_epi16(_mm512_load_si512(kPairs), (__m512i)_mm512_cvtne2ps_pbh(r1, r0));
}

}  // namespace grasp::kernels
