// GroupNorm of a channels-last bfloat16 CPU map in its own layout, two passes over memory forward and two
// backward. Why not torch's kernels: torch 2.13's channels-last bfloat16 GroupNorm is 3-15x slower than this
// on the decoder's few-channel maps at 196 x 200, and reordering to another layout or dtype first costs as
// much as the normalisation (see channels_last_group_norm.py). Statistics and coefficients are float32
// (double for the per-group combination); only the stored maps are bfloat16.
//
// Forward: per (image, channel) sums of x and x^2 over the pixels -> per-group mean and 1 / std ->
// y = x * scale[c] + shift[c]. Backward, with xhat = (x - mean) * rstd and dy' = dy * w:
//   dx = rstd * (dy' - mean_g(dy') - xhat * mean_g(dy' * xhat)) = dy * A[c] + x * B[g] + C[g],
// from the per-channel sums of dy and dy * x, one read of dy and x each pass.
#include <torch/extension.h>
#include <ATen/Parallel.h>
#include <cstring>
#include <vector>

namespace {

inline float bf16_to_float(uint16_t bits) {
  uint32_t word = static_cast<uint32_t>(bits) << 16;
  float value;
  std::memcpy(&value, &word, sizeof(value));
  return value;
}

// Round to nearest even, NaN kept NaN (as c10::BFloat16 does).
inline uint16_t float_to_bf16(float value) {
  uint32_t word;
  std::memcpy(&word, &value, sizeof(word));
  uint32_t rounded = (word + 0x7FFFu + ((word >> 16) & 1u)) >> 16;
  return ((word & 0x7FFFFFFFu) > 0x7F800000u) ? static_cast<uint16_t>(0x7FC0u) : static_cast<uint16_t>(rounded);
}

constexpr int64_t kChunks = 8;  // HW chunks per image: parallel work units with their own partial sums

// Per-(image, channel) sums of a and of a * b (b == nullptr: of a * a) over the H * W pixels, in float.
void channel_sums(const uint16_t* a, const uint16_t* b, int64_t batch, int64_t pixels, int64_t channels,
                  std::vector<float>& sum_a, std::vector<float>& sum_ab) {
  std::vector<float> partial(static_cast<size_t>(batch * kChunks * channels * 2), 0.f);
  at::parallel_for(0, batch * kChunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t unit = begin; unit < end; ++unit) {
      const int64_t image = unit / kChunks, chunk = unit % kChunks;
      const int64_t first = pixels * chunk / kChunks, last = pixels * (chunk + 1) / kChunks;
      float* acc_a = partial.data() + unit * channels * 2;
      float* acc_ab = acc_a + channels;
      for (int64_t pixel = first; pixel < last; ++pixel) {
        const uint16_t* row_a = a + (image * pixels + pixel) * channels;
        const uint16_t* row_b = b ? b + (image * pixels + pixel) * channels : row_a;
        for (int64_t c = 0; c < channels; ++c) {
          const float value_a = bf16_to_float(row_a[c]);
          acc_a[c] += value_a;
          acc_ab[c] += value_a * bf16_to_float(row_b[c]);
        }
      }
    }
  });
  sum_a.assign(static_cast<size_t>(batch * channels), 0.f);
  sum_ab.assign(static_cast<size_t>(batch * channels), 0.f);
  for (int64_t unit = 0; unit < batch * kChunks; ++unit) {
    const int64_t image = unit / kChunks;
    const float* acc_a = partial.data() + unit * channels * 2;
    for (int64_t c = 0; c < channels; ++c) {
      sum_a[image * channels + c] += acc_a[c];
      sum_ab[image * channels + c] += acc_a[channels + c];
    }
  }
}

// out = a * coef_a[image, c] + b * coef_b[image, c] + constant[image, c] (b == nullptr: no b term), as bf16.
void affine_pass(const uint16_t* a, const uint16_t* b, const float* coef_a, const float* coef_b,
                 const float* constant, uint16_t* out, int64_t batch, int64_t pixels, int64_t channels) {
  at::parallel_for(0, batch * kChunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t unit = begin; unit < end; ++unit) {
      const int64_t image = unit / kChunks, chunk = unit % kChunks;
      const int64_t first = pixels * chunk / kChunks, last = pixels * (chunk + 1) / kChunks;
      const float* ca = coef_a + image * channels;
      const float* cb = coef_b ? coef_b + image * channels : nullptr;
      const float* k = constant + image * channels;
      for (int64_t pixel = first; pixel < last; ++pixel) {
        const int64_t offset = (image * pixels + pixel) * channels;
        if (b) {
          for (int64_t c = 0; c < channels; ++c)
            out[offset + c] = float_to_bf16(bf16_to_float(a[offset + c]) * ca[c] +
                                            bf16_to_float(b[offset + c]) * cb[c] + k[c]);
        } else {
          for (int64_t c = 0; c < channels; ++c)
            out[offset + c] = float_to_bf16(bf16_to_float(a[offset + c]) * ca[c] + k[c]);
        }
      }
    }
  });
}

void check_input(const torch::Tensor& x, const char* name) {
  TORCH_CHECK(x.device().is_cpu() && x.scalar_type() == torch::kBFloat16 && x.dim() == 4 &&
                  x.is_contiguous(at::MemoryFormat::ChannelsLast),
              name, " must be a CPU bfloat16 channels-last B x C x H x W tensor");
}

}  // namespace

// Returns (y, mean, rstd): y like x, mean and rstd B x G float32.
std::vector<torch::Tensor> group_norm_forward(torch::Tensor x, torch::Tensor weight, torch::Tensor bias,
                                              int64_t groups, double eps) {
  check_input(x, "x");
  const int64_t batch = x.size(0), channels = x.size(1), pixels = x.size(2) * x.size(3);
  TORCH_CHECK(groups > 0 && channels % groups == 0, "channels ", channels, " not divisible by groups ", groups);
  TORCH_CHECK(weight.numel() == channels && bias.numel() == channels, "weight and bias need ", channels, " values");
  const int64_t per_group = channels / groups;
  auto weight_f = weight.to(torch::kFloat).contiguous(), bias_f = bias.to(torch::kFloat).contiguous();
  const float* w = weight_f.data_ptr<float>();
  const float* b = bias_f.data_ptr<float>();
  const auto* data = reinterpret_cast<const uint16_t*>(x.data_ptr<at::BFloat16>());
  std::vector<float> sum, sum_sq;
  channel_sums(data, nullptr, batch, pixels, channels, sum, sum_sq);
  auto mean = torch::empty({batch, groups}, torch::kFloat), rstd = torch::empty({batch, groups}, torch::kFloat);
  float* mean_p = mean.data_ptr<float>();
  float* rstd_p = rstd.data_ptr<float>();
  std::vector<float> scale(batch * channels), shift(batch * channels);
  const double count = static_cast<double>(pixels * per_group);
  for (int64_t image = 0; image < batch; ++image) {
    for (int64_t g = 0; g < groups; ++g) {
      double s = 0, ss = 0;
      for (int64_t c = g * per_group; c < (g + 1) * per_group; ++c) {
        s += sum[image * channels + c];
        ss += sum_sq[image * channels + c];
      }
      const double m = s / count, variance = std::max(ss / count - m * m, 0.0), r = 1.0 / std::sqrt(variance + eps);
      mean_p[image * groups + g] = static_cast<float>(m);
      rstd_p[image * groups + g] = static_cast<float>(r);
      for (int64_t c = g * per_group; c < (g + 1) * per_group; ++c) {
        scale[image * channels + c] = static_cast<float>(r * w[c]);
        shift[image * channels + c] = static_cast<float>(b[c] - m * r * w[c]);
      }
    }
  }
  auto y = torch::empty_like(x, x.options(), at::MemoryFormat::ChannelsLast);
  affine_pass(data, nullptr, scale.data(), nullptr, shift.data(),
              reinterpret_cast<uint16_t*>(y.data_ptr<at::BFloat16>()), batch, pixels, channels);
  return {y, mean, rstd};
}

// Returns (dx, dweight, dbias).
std::vector<torch::Tensor> group_norm_backward(torch::Tensor dy, torch::Tensor x, torch::Tensor mean,
                                               torch::Tensor rstd, torch::Tensor weight, int64_t groups) {
  check_input(x, "x");
  check_input(dy, "dy");
  TORCH_CHECK(dy.sizes() == x.sizes(), "dy ", dy.sizes(), " and x ", x.sizes(), " differ");
  const int64_t batch = x.size(0), channels = x.size(1), pixels = x.size(2) * x.size(3);
  const int64_t per_group = channels / groups;
  auto weight_f = weight.to(torch::kFloat).contiguous();
  const float* w = weight_f.data_ptr<float>();
  const float* mean_p = mean.data_ptr<float>();
  const float* rstd_p = rstd.data_ptr<float>();
  const auto* x_data = reinterpret_cast<const uint16_t*>(x.data_ptr<at::BFloat16>());
  const auto* dy_data = reinterpret_cast<const uint16_t*>(dy.data_ptr<at::BFloat16>());
  std::vector<float> sum_dy, sum_dy_x;
  channel_sums(dy_data, x_data, batch, pixels, channels, sum_dy, sum_dy_x);
  auto dweight = torch::zeros({channels}, torch::kFloat), dbias = torch::zeros({channels}, torch::kFloat);
  float* dw = dweight.data_ptr<float>();
  float* db = dbias.data_ptr<float>();
  std::vector<float> coef_dy(batch * channels), coef_x(batch * channels), constant(batch * channels);
  const double count = static_cast<double>(pixels * per_group);
  for (int64_t image = 0; image < batch; ++image) {
    for (int64_t g = 0; g < groups; ++g) {
      const double m = mean_p[image * groups + g], r = rstd_p[image * groups + g];
      double sum_wdy = 0, sum_wdy_xhat = 0;
      for (int64_t c = g * per_group; c < (g + 1) * per_group; ++c) {
        const double s1 = sum_dy[image * channels + c], s2 = sum_dy_x[image * channels + c];
        const double dy_xhat = (s2 - m * s1) * r;
        dw[c] += static_cast<float>(dy_xhat);
        db[c] += static_cast<float>(s1);
        sum_wdy += w[c] * s1;
        sum_wdy_xhat += w[c] * dy_xhat;
      }
      const double m1 = sum_wdy / count, m2 = sum_wdy_xhat / count;
      for (int64_t c = g * per_group; c < (g + 1) * per_group; ++c) {
        coef_dy[image * channels + c] = static_cast<float>(r * w[c]);
        coef_x[image * channels + c] = static_cast<float>(-r * r * m2);
        constant[image * channels + c] = static_cast<float>(-r * m1 + r * r * m2 * m);
      }
    }
  }
  auto dx = torch::empty_like(x, x.options(), at::MemoryFormat::ChannelsLast);
  affine_pass(x_data, dy_data, coef_x.data(), coef_dy.data(), constant.data(),
              reinterpret_cast<uint16_t*>(dx.data_ptr<at::BFloat16>()), batch, pixels, channels);
  return {dx, dweight, dbias};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.def("forward", &group_norm_forward, "channels-last bfloat16 GroupNorm forward");
  module.def("backward", &group_norm_backward, "channels-last bfloat16 GroupNorm backward");
}
