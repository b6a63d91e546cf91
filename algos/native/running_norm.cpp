// VecNormalize's observation statistics and normalisation for a batch, in one pass each (algos/sb3_native.py).
//
// running_normalize: for x (n, D) float32 (one observation key, D = the key's flattened shape)
//   1. (update != 0) the batch mean and variance per column from float64 sums shifted by the running mean
//      (sum (x - m), sum (x - m)^2: no cancellation), combined with the running (mean, var, count) by SB3's
//      RunningMeanStd.update_from_moments formula, operation for operation in float64 with contraction off
//      (so the same rounding as its numpy code for the same batch moments), into new_mean / new_var;
//   2. out = clip((x - float32(mean)) * float32(1 / sqrt(var + eps)), -clip, clip) in float32 with the (new)
//      statistics — SwarmVecNormalize's float32 arithmetic, bit for bit; columns with keep[j] != 0 are copied.
// running_update_f64: step 1 alone for a float64 batch (the discounted returns of the reward normalisation).
// Built by algos/native (g++ -O3, the host's vector ISA).
#include <cmath>
#include <cstdint>
#include <vector>

#if defined(__clang__)
#define NO_CONTRACT
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#define NO_CONTRACT __attribute__((optimize("fp-contract=off")))
#else
#define NO_CONTRACT
#endif

namespace {

thread_local std::vector<double> sums;

template <typename T>
void batch_moments(int64_t n, int64_t D, const T* __restrict x, const double* __restrict mean, double* __restrict s1,
                   double* __restrict s2) {
  for (int64_t j = 0; j < D; ++j) s1[j] = 0.0, s2[j] = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    const T* row = x + i * D;
    for (int64_t j = 0; j < D; ++j) {
      const double d = static_cast<double>(row[j]) - mean[j];
      s1[j] += d, s2[j] += d * d;
    }
  }
}

// SB3's update_from_moments (stable_baselines3/common/running_mean_std.py), elementwise, same operation order.
NO_CONTRACT void combine(int64_t n, int64_t D, const double* mean, const double* var, double count, const double* s1,
                         const double* s2, double* new_mean, double* new_var) {
  const double bc = static_cast<double>(n), tot = count + bc;
  for (int64_t j = 0; j < D; ++j) {
    const double shift = s1[j] / bc;
    const double batch_mean = mean[j] + shift;
    double batch_var = s2[j] / bc - shift * shift;
    if (batch_var < 0.0) batch_var = 0.0;
    const double delta = batch_mean - mean[j];
    new_mean[j] = mean[j] + delta * bc / tot;
    const double m_a = var[j] * count;
    const double m_b = batch_var * bc;
    const double m_2 = m_a + m_b + delta * delta * count * bc / tot;
    new_var[j] = m_2 / tot;
  }
}

template <typename T>
int update(int64_t n, int64_t D, const T* x, const double* mean, const double* var, double count, double* new_mean,
           double* new_var) {
  if (n < 1 || D < 1 || !(count >= 0.0)) return 1;
  sums.resize(2 * D);
  batch_moments(n, D, x, mean, sums.data(), sums.data() + D);
  combine(n, D, mean, var, count, sums.data(), sums.data() + D, new_mean, new_var);
  return 0;
}

}  // namespace

extern "C" {

// Returns 0 on success, 1 for bad sizes. keep: D flags or NULL.
int running_normalize(int64_t n, int64_t D, const float* x, int32_t do_update, const double* mean, const double* var,
                      double count, double eps, double clip, const uint8_t* keep, double* new_mean, double* new_var,
                      float* out) {
  if (n < 0 || D < 1) return 1;
  if (do_update && n > 0) {
    if (update(n, D, x, mean, var, count, new_mean, new_var)) return 1;
    mean = new_mean, var = new_var;
  }
  std::vector<float> m32(D), s32(D);
  for (int64_t j = 0; j < D; ++j) {
    m32[j] = static_cast<float>(mean[j]);
    s32[j] = static_cast<float>(1.0 / std::sqrt(var[j] + eps));
  }
  const float hi = static_cast<float>(clip), lo = -hi;
  const float* mp = m32.data();
  const float* sp = s32.data();
  for (int64_t i = 0; i < n; ++i) {
    const float* row = x + i * D;
    float* o = out + i * D;
    for (int64_t j = 0; j < D; ++j) {
      const float v = (row[j] - mp[j]) * sp[j];
      o[j] = v < lo ? lo : (v > hi ? hi : v);
    }
    if (keep)
      for (int64_t j = 0; j < D; ++j)
        if (keep[j]) o[j] = row[j];
  }
  return 0;
}

int running_update_f64(int64_t n, int64_t D, const double* x, const double* mean, const double* var, double count,
                       double* new_mean, double* new_var) {
  return update(n, D, x, mean, var, count, new_mean, new_var);
}

}  // extern "C"
