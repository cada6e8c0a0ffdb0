#include "synth/texture.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "mvr/core/error.h"

namespace mvr::synth {
namespace {

// Position in the palette of a unit-variance noise value: a soft S-curve that never saturates
// (so the extremes keep their detail); at contrast 1, +-2 sigma reach 14 % / 86 % of the palette.
// tanh by a Pade approximant (within 2.5e-2 of it, monotonic, exactly +-1 beyond +-3): the curve
// only has to be smooth and S-shaped, and std::tanh was a tenth of the rendering time.
inline float SoftClip(float x) {
  if (x >= 3.0f) return 1.0f;
  if (x <= -3.0f) return -1.0f;
  const float x2 = x * x;
  return x * (27.0f + x2) / (27.0f + 9.0f * x2);
}

inline float NoiseToPalette(float n, float contrast) {
  return 0.5f + 0.5f * SoftClip(0.45f * contrast * n);
}

struct GammaTable {
  std::array<float, 256> v;
  GammaTable() {
    for (int i = 0; i < 256; ++i) v[i] = std::pow(i / 255.0f, 2.2f);
  }
};
const GammaTable kGamma;

inline float Clamp01(float x) {
  return x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x);
}

}  // namespace

float DecodeGamma(uint8_t v) {
  return kGamma.v[v];
}

CompiledTexture::CompiledTexture(const TextureDesc& d, const Eigen::Vector3d& diffuse)
    : type_(d.type),
      diffuse_(diffuse.cast<float>()),
      scale_(static_cast<float>(d.scale)),
      contrast_(static_cast<float>(d.contrast)),
      detail_(static_cast<float>(d.detail)),
      variation_(static_cast<float>(d.variation)),
      mortar_(static_cast<float>(d.mortar)),
      turbulence_(static_cast<float>(d.turbulence)),
      tile_size_(d.tile_size.cast<float>()),
      uv_scale_(d.uv_scale.cast<float>()),
      band_direction_(d.band_direction.normalized().cast<float>()),
      seed_(static_cast<uint32_t>(d.seed ^ (d.seed >> 32))) {
  for (const Eigen::Vector3d& c : d.colors) palette_.push_back(c.cast<float>());
  if (palette_.empty()) palette_.push_back(diffuse_);
  if (palette_.size() == 1) palette_.push_back(palette_[0]);
  noise_.octaves = d.octaves;
  noise_.lacunarity = static_cast<float>(d.lacunarity);
  noise_.gain = static_cast<float>(d.gain);
  noise_.seed = Fmix32(seed_ ^ 0x51ed270bu);
  noise_.absolute = d.type == TextureType::kTurbulence;
  detail_noise_ = noise_;
  detail_noise_.seed = Fmix32(seed_ ^ 0x2c1b3c6du);
  detail_noise_.absolute = d.type == TextureType::kMarble;
  if (d.type == TextureType::kImage) {
    MVR_CHECK(!d.image.empty() && (d.image.channels == 3 || d.image.channels == 1));
    image_width_ = d.image.width;
    image_height_ = d.image.height;
    texels_.resize(static_cast<size_t>(image_width_) * image_height_ * 3);
    for (int y = 0; y < image_height_; ++y) {
      for (int x = 0; x < image_width_; ++x) {
        for (int c = 0; c < 3; ++c) {
          const uint8_t v = d.image(x, y, d.image.channels == 3 ? c : 0);
          texels_[(static_cast<size_t>(y) * image_width_ + x) * 3 + c] = kGamma.v[v];
        }
      }
    }
  }
}

Eigen::Vector3f CompiledTexture::Palette(float t) const {
  t = Clamp01(t) * static_cast<float>(palette_.size() - 1);
  const int i = std::min(static_cast<int>(t), static_cast<int>(palette_.size()) - 2);
  const float f = t - static_cast<float>(i);
  return palette_[i] + f * (palette_[i + 1] - palette_[i]);
}

float CompiledTexture::Detail(const Eigen::Vector3f& p, float footprint) const {
  if (detail_ <= 0.0f) return 1.0f;
  const float n = detail_noise_.Eval(p * scale_ * 8.0f, footprint * scale_ * 8.0f);
  return std::max(0.0f, 1.0f + detail_ * n);
}

Eigen::Vector3f CompiledTexture::Image(const Eigen::Vector2f& uv) const {
  // Texel centres at (i + 0.5) / width; v = 0 is the bottom row of the image.
  const float x = uv.x() * image_width_ - 0.5f;
  const float y = (1.0f - uv.y()) * image_height_ - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float ax = x - fx, ay = y - fy;
  auto wrap = [](int i, int n) {
    i %= n;
    return i < 0 ? i + n : i;
  };
  const int x0 = wrap(static_cast<int>(fx), image_width_), x1 = wrap(x0 + 1, image_width_);
  const int y0 = wrap(static_cast<int>(fy), image_height_), y1 = wrap(y0 + 1, image_height_);
  auto texel = [&](int xi, int yi) {
    const float* t = &texels_[(static_cast<size_t>(yi) * image_width_ + xi) * 3];
    return Eigen::Vector3f(t[0], t[1], t[2]);
  };
  return (1 - ay) * ((1 - ax) * texel(x0, y0) + ax * texel(x1, y0)) +
         ay * ((1 - ax) * texel(x0, y1) + ax * texel(x1, y1));
}

Eigen::Vector3f CompiledTexture::Albedo(const Eigen::Vector3f& p, const Eigen::Vector2f& uv,
                                        float footprint) const {
  switch (type_) {
    case TextureType::kNone:
      return diffuse_;
    case TextureType::kFbm:
    case TextureType::kTurbulence: {
      const float n = noise_.Eval(p * scale_, footprint * scale_);
      return Palette(NoiseToPalette(n, contrast_));
    }
    case TextureType::kMarble: {
      // Sine bands along band_direction, bent by turbulence; a fine grain on top keeps the
      // surface matchable between the veins.
      const float turb = detail_noise_.Eval(p * scale_, footprint * scale_);
      const float phase = 6.2831853f * scale_ * band_direction_.dot(p) + turbulence_ * 0.5f * turb;
      const float grain = noise_.Eval(p * scale_ * 4.0f, footprint * scale_ * 4.0f);
      return Palette(0.5f + 0.4f * SoftClip(contrast_ * std::sin(phase)) + 0.08f * grain);
    }
    case TextureType::kChecker: {
      const Eigen::Vector3f q = p * scale_;
      const int parity =
          (static_cast<int>(std::floor(q.x())) + static_cast<int>(std::floor(q.y())) +
           static_cast<int>(std::floor(q.z()))) &
          1;
      return palette_[parity] * Detail(p, footprint);
    }
    case TextureType::kTiles: {
      const float u = uv.x() * uv_scale_.x() / tile_size_.x();
      const float v = uv.y() * uv_scale_.y() / tile_size_.y();
      const float row = std::floor(v);
      const float us = u + (static_cast<int>(row) & 1 ? 0.5f : 0.0f);  // running bond
      const float col = std::floor(us);
      const float fu = us - col, fv = v - row;
      const float mu = mortar_ * tile_size_.y() / tile_size_.x();  // same joint width both ways
      const float detail = Detail(p, footprint);
      if (fu < mu || fv < mortar_) return palette_[1] * detail;
      float gain = 1.0f;
      if (variation_ > 0.0f) {
        const uint32_t h =
            Fmix32(static_cast<uint32_t>(static_cast<int32_t>(col)) * 0x8da6b343u ^
                   static_cast<uint32_t>(static_cast<int32_t>(row)) * 0xd8163841u ^ seed_);
        gain = 1.0f + variation_ * (static_cast<float>(h >> 8) * (2.0f / 16777216.0f) - 1.0f);
      }
      return palette_[0] * (gain * detail);
    }
    case TextureType::kImage:
      return Image(uv.cwiseProduct(uv_scale_)) * Detail(p, footprint);
  }
  return diffuse_;
}

}  // namespace mvr::synth
