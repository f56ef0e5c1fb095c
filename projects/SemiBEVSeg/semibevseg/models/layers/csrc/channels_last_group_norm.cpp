// GroupNorm of a channels-last bfloat16 CPU map in its own layout, two passes over memory forward and two
// backward, optionally fused with a residual add and a ReLU after it (the decoder's bottlenecks:
// relu(norm(x)) and relu(norm(x) + identity)). Why not torch's kernels: torch 2.13's channels-last bfloat16
// GroupNorm is 3-15x slower than this on the decoder's few-channel maps at 196 x 200, and reordering to another
// layout or dtype first costs as much as the normalisation (see channels_last_group_norm.py); the fused add and
// ReLU save their own passes over the map forward and the ReLU's mask pass backward. Statistics and
// coefficients are float32 (double for the per-group combination); only the stored maps are bfloat16.
//
// Forward: per (image, channel) sums of x and x^2 over the pixels -> per-group mean and 1 / std ->
// y = act(x * scale[c] + shift[c] [+ residual]). Backward: with ReLU, dz = dy where y > 0 (0 elsewhere, as
// torch's threshold_backward), else dz = dy; dz is also the residual's gradient. With xhat = (x - mean) * rstd
// and dz' = dz * w:
//   dx = rstd * (dz' - mean_g(dz') - xhat * mean_g(dz' * xhat)) = dz * A[c] + x * B[g] + C[g],
// from the per-channel sums of dz and dz * x, one read of dz and x each pass.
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

// Per-(image, channel) sums of a and of a * b (b == nullptr: of a * a) over the H * W pixels, in float. Masked:
// a counts only where !(mask <= 0) (a ReLU's output: torch's threshold_backward), and the masked a is written
// to masked_out.
template <bool Masked>
void channel_sums(const uint16_t* a, const uint16_t* b, const uint16_t* mask, uint16_t* masked_out, int64_t batch,
                  int64_t pixels, int64_t channels, std::vector<float>& sum_a, std::vector<float>& sum_ab) {
  std::vector<float> partial(static_cast<size_t>(batch * kChunks * channels * 2), 0.f);
  at::parallel_for(0, batch * kChunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t unit = begin; unit < end; ++unit) {
      const int64_t image = unit / kChunks, chunk = unit % kChunks;
      const int64_t first = pixels * chunk / kChunks, last = pixels * (chunk + 1) / kChunks;
      float* acc_a = partial.data() + unit * channels * 2;
      float* acc_ab = acc_a + channels;
      for (int64_t pixel = first; pixel < last; ++pixel) {
        const int64_t offset = (image * pixels + pixel) * channels;
        const uint16_t* row_a = a + offset;
        const uint16_t* row_b = b ? b + offset : row_a;
        for (int64_t c = 0; c < channels; ++c) {
          uint16_t bits = row_a[c];
          if (Masked) {
            bits = bf16_to_float(mask[offset + c]) <= 0.f ? static_cast<uint16_t>(0) : bits;
            masked_out[offset + c] = bits;
          }
          const float value_a = bf16_to_float(bits);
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

inline float activate(float value, bool relu) { return relu ? (value > 0.f || value != value ? value : 0.f) : value; }

// out = act(a * coef_a[image, c] + b * coef_b[image, c] + constant[image, c]) (b == nullptr: no b term), as
// bf16. ReLU keeps NaN, as torch's does.
template <bool Relu>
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
            out[offset + c] = float_to_bf16(activate(
                bf16_to_float(a[offset + c]) * ca[c] + bf16_to_float(b[offset + c]) * cb[c] + k[c], Relu));
        } else {
          for (int64_t c = 0; c < channels; ++c)
            out[offset + c] = float_to_bf16(activate(bf16_to_float(a[offset + c]) * ca[c] + k[c], Relu));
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

// Returns (y, mean, rstd): y = act(norm(x) [+ residual]) like x, mean and rstd B x G float32.
std::vector<torch::Tensor> group_norm_forward(torch::Tensor x, torch::Tensor weight, torch::Tensor bias,
                                              int64_t groups, double eps, std::optional<torch::Tensor> residual,
                                              bool relu) {
  check_input(x, "x");
  if (residual) {
    check_input(*residual, "residual");
    TORCH_CHECK(residual->sizes() == x.sizes(), "residual ", residual->sizes(), " and x ", x.sizes(), " differ");
  }
  const int64_t batch = x.size(0), channels = x.size(1), pixels = x.size(2) * x.size(3);
  TORCH_CHECK(groups > 0 && channels % groups == 0, "channels ", channels, " not divisible by groups ", groups);
  TORCH_CHECK(weight.numel() == channels && bias.numel() == channels, "weight and bias need ", channels, " values");
  const int64_t per_group = channels / groups;
  auto weight_f = weight.to(torch::kFloat).contiguous(), bias_f = bias.to(torch::kFloat).contiguous();
  const float* w = weight_f.data_ptr<float>();
  const float* b = bias_f.data_ptr<float>();
  const auto* data = reinterpret_cast<const uint16_t*>(x.data_ptr<at::BFloat16>());
  std::vector<float> sum, sum_sq;
  channel_sums<false>(data, nullptr, nullptr, nullptr, batch, pixels, channels, sum, sum_sq);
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
  auto* out = reinterpret_cast<uint16_t*>(y.data_ptr<at::BFloat16>());
  const std::vector<float> ones(residual ? batch * channels : 0, 1.f);
  const auto* residual_data =
      residual ? reinterpret_cast<const uint16_t*>(residual->data_ptr<at::BFloat16>()) : nullptr;
  const float* residual_coef = residual ? ones.data() : nullptr;
  if (relu)
    affine_pass<true>(data, residual_data, scale.data(), residual_coef, shift.data(), out, batch, pixels, channels);
  else
    affine_pass<false>(data, residual_data, scale.data(), residual_coef, shift.data(), out, batch, pixels, channels);
  return {y, mean, rstd};
}

// Returns (dx, dweight, dbias, dz): dz is the gradient of norm(x) [+ residual], so the residual's (dy itself
// without ReLU). relu_output: the forward's y when it applied the ReLU, else None.
std::vector<torch::Tensor> group_norm_backward(torch::Tensor dy, torch::Tensor x, torch::Tensor mean,
                                               torch::Tensor rstd, torch::Tensor weight, int64_t groups,
                                               std::optional<torch::Tensor> relu_output) {
  check_input(x, "x");
  check_input(dy, "dy");
  TORCH_CHECK(dy.sizes() == x.sizes(), "dy ", dy.sizes(), " and x ", x.sizes(), " differ");
  if (relu_output) {
    check_input(*relu_output, "relu_output");
    TORCH_CHECK(relu_output->sizes() == x.sizes(), "relu_output ", relu_output->sizes(), " and x ", x.sizes(),
                " differ");
  }
  const int64_t batch = x.size(0), channels = x.size(1), pixels = x.size(2) * x.size(3);
  const int64_t per_group = channels / groups;
  auto weight_f = weight.to(torch::kFloat).contiguous();
  const float* w = weight_f.data_ptr<float>();
  const float* mean_p = mean.data_ptr<float>();
  const float* rstd_p = rstd.data_ptr<float>();
  const auto* x_data = reinterpret_cast<const uint16_t*>(x.data_ptr<at::BFloat16>());
  auto dz = relu_output ? torch::empty_like(dy, dy.options(), at::MemoryFormat::ChannelsLast) : dy;
  const auto* dz_data = reinterpret_cast<const uint16_t*>(dz.data_ptr<at::BFloat16>());
  std::vector<float> sum_dy, sum_dy_x;
  if (relu_output)
    channel_sums<true>(reinterpret_cast<const uint16_t*>(dy.data_ptr<at::BFloat16>()), x_data,
                       reinterpret_cast<const uint16_t*>(relu_output->data_ptr<at::BFloat16>()),
                       reinterpret_cast<uint16_t*>(dz.data_ptr<at::BFloat16>()), batch, pixels, channels, sum_dy,
                       sum_dy_x);
  else
    channel_sums<false>(dz_data, x_data, nullptr, nullptr, batch, pixels, channels, sum_dy, sum_dy_x);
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
  affine_pass<false>(x_data, dz_data, coef_x.data(), coef_dy.data(), constant.data(),
                     reinterpret_cast<uint16_t*>(dx.data_ptr<at::BFloat16>()), batch, pixels, channels);
  return {dx, dweight, dbias, dz};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.def("forward", &group_norm_forward, "channels-last bfloat16 GroupNorm (+ residual, ReLU) forward",
             pybind11::arg("x"), pybind11::arg("weight"), pybind11::arg("bias"), pybind11::arg("groups"),
             pybind11::arg("eps"), pybind11::arg("residual") = pybind11::none(), pybind11::arg("relu") = false);
  module.def("backward", &group_norm_backward, "channels-last bfloat16 GroupNorm (+ residual, ReLU) backward",
             pybind11::arg("dy"), pybind11::arg("x"), pybind11::arg("mean"), pybind11::arg("rstd"),
             pybind11::arg("weight"), pybind11::arg("groups"), pybind11::arg("relu_output") = pybind11::none());
}
