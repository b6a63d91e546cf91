// Rollout kernel of SB3's actor-critic with mean-embedding set extractors (algos/sb3_native.py).
//
// For a batch of B observations (neighbour rows (B, K, F), mask (B, K), local features (B, L)) it computes
// in one pass, per agent and without materialising any (B, K, H) activations:
//   pooled_h = mean_{k: mask_k > 0.5} relu(b_h + rows_k W_h)           (the actor's and the critic's embedding)
//   x_h = act(... act(W_1 [pooled_h, local] + b_1) ...)                  (each head's MLP, ReLU or Tanh)
//   mean = W_a x_pi + b_a,  value = W_v x_vf + b_v
//   action = mean + exp(log_std) * noise,  log_prob = sum_a (-noise_a^2 / 2 - log_std_a - log(2 pi) / 2)
// (SB3's DiagGaussianDistribution with the caller's standard-normal noise; no noise: the mean).
// Weights are read from the caller's (torch) buffers at every call and packed here (transposed, zero-padded to
// the vector blocks: padded units are exactly 0 and read by zero weights), so a call always uses the current
// weights. float32 throughout, FMA contraction: equal to torch's float32 forward up to summation order.
// Built by algos/native (g++ -O3, the host's vector ISA); plain C++17 with GCC vector extensions.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "vec8.h"

namespace {

using namespace pszoo_vec8;
constexpr int EBLOCK = 2 * LANES;  // embedding units per inner loop
constexpr int MBLOCK = 2 * LANES;  // MLP output units per pass
constexpr int TILE = 6;            // agents per MLP pass (6 x 2 accumulators: all chains independent)

inline v8 vselect(v8i m, v8 a, v8 b) { return (v8)((m & (v8i)a) | (~m & (v8i)b)); }

// exp(x) for x <= 0 (x < -87 gives exp(-87)): x = n ln2 + r, |r| <= ln2 / 2, degree-7 Taylor polynomial of e^r
// (truncation < 1e-8 relative), 2^n from the exponent bits.
inline v8 vexp_nonpos(v8 x) {
  x = vmax(vset(-87.0f), x);  // NaN stays NaN
  const v8 magic = vset(12582912.0f);  // 1.5 * 2^23: adding and subtracting it rounds to an integer
  const v8 n = (x * vset(1.44269504088896341f) + magic) - magic;
  v8 r = x - n * vset(0.693359375f);  // ln 2 in two parts (the first exact in a few bits)
  r = r - n * vset(-2.12194440e-4f);
  v8 p = vset(1.0f / 5040.0f);
  p = p * r + vset(1.0f / 720.0f);
  p = p * r + vset(1.0f / 120.0f);
  p = p * r + vset(1.0f / 24.0f);
  p = p * r + vset(1.0f / 6.0f);
  p = p * r + vset(0.5f);
  p = p * r + vset(1.0f);
  p = p * r + vset(1.0f);
  const v8i bits = (__builtin_convertvector(n, v8i) + 127) << 23;
  return p * (v8)bits;
}

// tanh: the odd Taylor polynomial to x^9 for |x| < 0.25 (error < 1e-8 relative), else
// sign(x) (1 - e) / (1 + e) with e = exp(-2 |x|) (a few float32 ulps).
inline v8 vtanh(v8 x) {
  const v8i signbit = (v8i)x & (v8i)vset(-0.0f);
  const v8 ax = (v8)((v8i)x & ~(v8i)vset(-0.0f));
  const v8 e = vexp_nonpos(vset(-2.0f) * ax);
  const v8 big = (v8)((v8i)((vset(1.0f) - e) / (vset(1.0f) + e)) | signbit);
  const v8 x2 = x * x;
  v8 p = vset(62.0f / 2835.0f);
  p = p * x2 - vset(17.0f / 315.0f);
  p = p * x2 + vset(2.0f / 15.0f);
  p = p * x2 - vset(1.0f / 3.0f);
  const v8 small = x + x * x2 * p;
  return vselect(ax < vset(0.25f), small, big);
}

inline int64_t pad(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

// One head's packed weights: the first layer reads [pooled (He padded to Hp), local (L)].
struct Head {
  int64_t He = 0, Hp = 0, off = 0;  // embedding units, padded, offset in the concatenated embedding
  std::vector<int64_t> in, out;     // padded widths per MLP layer (in[0] = Hp + L)
  std::vector<std::vector<float>> wt, b;  // transposed (in, out) weights, biases
  int64_t O = 0, lastp = 0;
  std::vector<float> ow, ob;        // output layer (O, lastp), (O)
};

struct Work {
  std::vector<float> emb_w, emb_b;  // (F, Hc), (Hc): both heads' embeddings side by side
  Head head[2];
  std::vector<float> rows, pooled, x[2];
  std::vector<int32_t> idx;
};

thread_local Work work;

// Packs an nn.Linear weight (out, in) into a transposed, zero-padded (inp, outp) block; rows [r0, r0 + n) of
// the packed block take the columns [c0, c0 + n) of the weight.
void pack_rows(std::vector<float>& wt, int64_t outp, const float* w, int64_t out, int64_t in, int64_t c0, int64_t n,
               int64_t r0) {
  for (int64_t j = 0; j < n; ++j)
    for (int64_t o = 0; o < out; ++o) wt[(r0 + j) * outp + o] = w[o * in + c0 + j];
}

// The masked mean of relu(b + rows W) over the valid rows of one agent, units [h0, h1) of the concatenated
// embedding (multiples of EBLOCK). FT > 0: F known at compile time (FT <= 4: the weights stay in registers).
template <int FT>
void embed(const float* __restrict rr, int32_t n, int64_t Fr, const float* __restrict W, const float* __restrict bias,
           int64_t Hc, int64_t h0, int64_t h1, float* __restrict pooled) {
  const int64_t F = FT > 0 ? FT : Fr;
  const v8 zero = vset(0.0f);
  const v8 inv = vset(n > 0 ? 1.0f / static_cast<float>(n) : 0.0f);
  for (int64_t h = h0; h < h1; h += EBLOCK) {
    const v8 b0 = vload(bias + h), b1 = vload(bias + h + LANES);
    v8 acc0 = zero, acc1 = zero;
    if (FT > 0 && FT <= 4) {
      v8 w0[4 > FT ? 4 : FT], w1[4 > FT ? 4 : FT];
      for (int64_t f = 0; f < F; ++f) w0[f] = vload(W + f * Hc + h), w1[f] = vload(W + f * Hc + h + LANES);
      for (int32_t k = 0; k < n; ++k) {
        const float* r = rr + k * F;
        v8 z0 = b0, z1 = b1;
        for (int64_t f = 0; f < F; ++f) {
          const v8 x = vset(r[f]);
          z0 += x * w0[f], z1 += x * w1[f];
        }
        acc0 += vmax(zero, z0), acc1 += vmax(zero, z1);
      }
    } else {
      for (int32_t k = 0; k < n; ++k) {
        const float* r = rr + k * F;
        v8 z0 = b0, z1 = b1;
        for (int64_t f = 0; f < F; ++f) {
          const v8 x = vset(r[f]);
          z0 += x * vload(W + f * Hc + h), z1 += x * vload(W + f * Hc + h + LANES);
        }
        acc0 += vmax(zero, z0), acc1 += vmax(zero, z1);
      }
    }
    vstore(pooled + h, acc0 * inv), vstore(pooled + h + LANES, acc1 * inv);
  }
}

typedef void (*EmbedFn)(const float*, int32_t, int64_t, const float*, const float*, int64_t, int64_t, int64_t,
                        float*);

EmbedFn embed_for(int64_t F) {
  switch (F) {
    case 1: return embed<1>;
    case 2: return embed<2>;
    case 3: return embed<3>;
    case 4: return embed<4>;
    case 5: return embed<5>;
    case 6: return embed<6>;
    case 7: return embed<7>;  // the "extended" pair features
    case 8: return embed<8>;
    default: return embed<0>;
  }
}

// y_a = act(b + x_a Wt) for NA agents (they share the weight loads; NA x 2 independent accumulators);
// act 0 = ReLU, 1 = Tanh.
template <int NA>
void dense(const float* const* x, int64_t in, const float* __restrict wt, const float* __restrict b, int64_t outp,
           int act, float* const* y) {
  for (int64_t o0 = 0; o0 < outp; o0 += MBLOCK) {
    v8 acc[NA][2];
    const v8 b0 = vload(b + o0), b1 = vload(b + o0 + LANES);
    for (int a = 0; a < NA; ++a) acc[a][0] = b0, acc[a][1] = b1;
    const float* row = wt + o0;
    for (int64_t k = 0; k < in; ++k, row += outp) {
      const v8 w0 = vload(row), w1 = vload(row + LANES);
      for (int a = 0; a < NA; ++a) {
        const v8 xs = vset(x[a][k]);
        acc[a][0] += xs * w0, acc[a][1] += xs * w1;
      }
    }
    for (int a = 0; a < NA; ++a)
      for (int v = 0; v < 2; ++v) {
        v8 r = acc[a][v];
        r = act == 0 ? vmax(vset(0.0f), r) : vtanh(r);
        vstore(y[a] + o0 + v * LANES, r);
      }
  }
}

typedef void (*DenseFn)(const float* const*, int64_t, const float*, const float*, int64_t, int, float* const*);
constexpr DenseFn DENSE[TILE + 1] = {nullptr, dense<1>, dense<2>, dense<3>, dense<4>, dense<5>, dense<6>};

// out_c = b_c + w_c . x for one agent (x padded to lastp, a multiple of LANES).
void output(const float* x, const Head& h, float* out) {
  for (int64_t c = 0; c < h.O; ++c) {
    const float* row = h.ow.data() + c * h.lastp;
    v8 s = vset(0.0f);
    for (int64_t o = 0; o < h.lastp; o += LANES) s += vload(row + o) * vload(x + o);
    float t = 0.0f;
    for (int l = 0; l < LANES; ++l) t += s[l];
    out[c] = h.ob[c] + t;
  }
}

}  // namespace

extern "C" {

// Returns 0 on success, a positive code for a bad argument.
//   rows (B, K, F), mask (B, K), local (B, L) (NULL when L = 0): float32, C-contiguous.
//   dims: n_pi, n_vf (MLP layers per head), He_pi, He_vf (embedding units), then the n_pi actor widths and
//         the n_vf critic widths.
//   params: emb_w_pi (F, He_pi), emb_b_pi, emb_w_vf (F, He_vf), emb_b_vf, the actor's layers (W (out, in), b)...,
//           the critic's layers..., action_w (A, last_pi), action_b (A), value_w (1, last_vf), value_b (1).
//   activation 0 = ReLU, 1 = Tanh; log_std (A); noise (B, A) or NULL (deterministic: the mean).
//   Outputs (NULL: not computed; actions NULL skips the actor, values NULL the critic): actions (B, A),
//   values (B), log_prob (B) (needs actions).
int set_actor_critic(int64_t B, int64_t K, int64_t F, int64_t L, int64_t A, const float* rows, const float* mask,
                     const float* local, const int64_t* dims, const float* const* params, int32_t activation,
                     const float* log_std, const float* noise, float* actions, float* values, float* log_prob) {
  if (B < 0 || K < 1 || F < 1 || L < 0 || A < 1 || (L > 0 && !local)) return 1;
  if (activation != 0 && activation != 1) return 2;
  if (!actions && !values) return 0;
  if (log_prob && !actions) return 1;
  Work& w = work;
  const int64_t nl[2] = {dims[0], dims[1]};
  if (nl[0] < 0 || nl[1] < 0) return 1;
  const int64_t* widths[2] = {dims + 4, dims + 4 + nl[0]};
  // ---- pack the weights (the caller's current ones)
  int64_t Hc = 0;
  for (int s = 0; s < 2; ++s) {
    Head& h = w.head[s];
    h.He = dims[2 + s];
    if (h.He < 1) return 1;
    h.Hp = pad(h.He, EBLOCK);
    h.off = Hc;
    Hc += h.Hp;
  }
  w.emb_w.assign(F * Hc, 0.0f);
  w.emb_b.assign(Hc, 0.0f);
  int64_t p = 0, maxw = 0;
  for (int s = 0; s < 2; ++s) {
    Head& h = w.head[s];
    const float *ew = params[p++], *eb = params[p++];
    for (int64_t f = 0; f < F; ++f) std::memcpy(&w.emb_w[f * Hc + h.off], ew + f * h.He, h.He * sizeof(float));
    std::memcpy(&w.emb_b[h.off], eb, h.He * sizeof(float));
  }
  for (int s = 0; s < 2; ++s) {
    Head& h = w.head[s];
    p = 4 + (s == 0 ? 0 : 2 * nl[0]);  // this head's layers, then (after both heads' layers) its output
    h.in.resize(nl[s]), h.out.resize(nl[s]), h.wt.resize(nl[s]), h.b.resize(nl[s]);
    int64_t in_true = h.He + L, in_pad = h.Hp + L;
    maxw = std::max(maxw, in_pad);
    for (int64_t l = 0; l < nl[s]; ++l) {
      const int64_t out = widths[s][l];
      if (out < 1) return 1;
      const int64_t outp = pad(out, MBLOCK);
      const float *W = params[p++], *b = params[p++];
      h.in[l] = in_pad, h.out[l] = outp;
      h.wt[l].assign(in_pad * outp, 0.0f);
      if (l == 0) {
        pack_rows(h.wt[l], outp, W, out, in_true, 0, h.He, 0);
        pack_rows(h.wt[l], outp, W, out, in_true, h.He, L, h.Hp);
      } else {
        pack_rows(h.wt[l], outp, W, out, in_true, 0, in_true, 0);
      }
      h.b[l].assign(outp, 0.0f);
      std::memcpy(h.b[l].data(), b, out * sizeof(float));
      in_true = out, in_pad = outp;
      maxw = std::max(maxw, outp);
    }
    h.O = s == 0 ? A : 1;
    p = 4 + 2 * (nl[0] + nl[1]) + 2 * s;
    const float *ow = params[p], *ob = params[p + 1];
    if (nl[s] == 0) {  // the output layer reads [pooled, local] itself: the pooled units keep their padded places
      h.lastp = pad(h.Hp + L, LANES);
      h.ow.assign(h.O * h.lastp, 0.0f);
      for (int64_t c = 0; c < h.O; ++c) {
        std::memcpy(&h.ow[c * h.lastp], ow + c * in_true, h.He * sizeof(float));
        std::memcpy(&h.ow[c * h.lastp + h.Hp], ow + c * in_true + h.He, L * sizeof(float));
      }
      maxw = std::max(maxw, h.lastp);
    } else {
      h.lastp = in_pad;
      h.ow.assign(h.O * in_pad, 0.0f);
      for (int64_t c = 0; c < h.O; ++c) std::memcpy(&h.ow[c * in_pad], ow + c * in_true, in_true * sizeof(float));
    }
    h.ob.assign(h.O, 0.0f);
    std::memcpy(h.ob.data(), ob, h.O * sizeof(float));
  }
  // ---- the batch, TILE agents at a time
  const int s0 = actions ? 0 : 1, s1 = values ? 2 : 1;
  const int64_t h0 = w.head[s0].off, h1 = s1 == 2 ? Hc : w.head[0].Hp;
  const EmbedFn emb = embed_for(F);
  w.rows.resize(K * F);
  w.pooled.resize(TILE * Hc);
  const int64_t stride = maxw + LANES;
  w.x[0].assign(TILE * stride, 0.0f), w.x[1].assign(TILE * stride, 0.0f);
  std::vector<float> sd(A), mu(TILE * A);
  double lp0 = 0.0;
  if (actions)
    for (int64_t c = 0; c < A; ++c) sd[c] = std::exp(log_std[c]), lp0 += log_std[c];
  const float lp_const = static_cast<float>(-(lp0 + 0.5 * static_cast<double>(A) * std::log(2.0 * M_PI)));
  for (int64_t b = 0; b < B; b += TILE) {
    const int na = static_cast<int>(std::min<int64_t>(TILE, B - b));
    for (int a = 0; a < na; ++a) {
      const float* R = rows + (b + a) * K * F;
      const float* M = mask + (b + a) * K;
      float* rr = w.rows.data();
      int32_t n = 0;
      for (int64_t k = 0; k < K; ++k) {
        if (!(M[k] > 0.5f)) continue;
        for (int64_t f = 0; f < F; ++f) rr[n * F + f] = R[k * F + f];
        ++n;
      }
      emb(n == K ? R : rr, n, F, w.emb_w.data(), w.emb_b.data(), Hc, h0, h1, w.pooled.data() + a * Hc);
    }
    for (int s = s0; s < s1; ++s) {
      const Head& h = w.head[s];
      float *xs[TILE], *ys[TILE];
      for (int a = 0; a < TILE; ++a) xs[a] = w.x[0].data() + a * stride, ys[a] = w.x[1].data() + a * stride;
      for (int a = 0; a < na; ++a) {
        std::memcpy(xs[a], w.pooled.data() + a * Hc + h.off, h.Hp * sizeof(float));
        if (L) std::memcpy(xs[a] + h.Hp, local + (b + a) * L, L * sizeof(float));
        std::fill(xs[a] + h.Hp + L, xs[a] + stride, 0.0f);
      }
      for (size_t l = 0; l < h.in.size(); ++l) {
        DENSE[na](xs, h.in[l], h.wt[l].data(), h.b[l].data(), h.out[l], activation, ys);
        std::swap(xs, ys);
      }
      for (int a = 0; a < na; ++a) {
        if (s == 1) {
          output(xs[a], h, values + b + a);
          continue;
        }
        float* m = mu.data() + a * A;
        output(xs[a], h, m);
        float* act = actions + (b + a) * A;
        if (!noise) {
          std::memcpy(act, m, A * sizeof(float));
          if (log_prob) log_prob[b + a] = lp_const;
          continue;
        }
        const float* z = noise + (b + a) * A;
        float q = 0.0f;
        for (int64_t c = 0; c < A; ++c) act[c] = m[c] + sd[c] * z[c], q += z[c] * z[c];
        if (log_prob) log_prob[b + a] = lp_const - 0.5f * q;
      }
    }
  }
  return 0;
}

}  // extern "C"
