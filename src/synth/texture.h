// Materials prepared for shading: textures turned into float palettes and noise stacks (internal).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/synth/scene.h"
#include "synth/noise.h"

namespace mvr::synth {

class CompiledTexture {
 public:
  CompiledTexture(const TextureDesc& desc, const Eigen::Vector3d& diffuse);
  // Diffuse albedo (linear RGB) at the object-local position p with texture coordinates uv;
  // footprint = size of the pixel on the surface in object units (0: unknown, full detail).
  Eigen::Vector3f Albedo(const Eigen::Vector3f& p, const Eigen::Vector2f& uv,
                         float footprint) const;

 private:
  Eigen::Vector3f Palette(float t) const;
  Eigen::Vector3f Image(const Eigen::Vector2f& uv) const;
  float Detail(const Eigen::Vector3f& p, float footprint) const;

  TextureType type_;
  Eigen::Vector3f diffuse_;
  std::vector<Eigen::Vector3f> palette_;
  float scale_, contrast_, detail_, variation_, mortar_, turbulence_;
  Eigen::Vector2f tile_size_, uv_scale_;
  Eigen::Vector3f band_direction_;
  OctaveStack noise_;         // main pattern
  OctaveStack detail_noise_;  // checker/tiles/image detail; marble turbulence
  uint32_t seed_;
  // Image texture: linear float texels (RGB), row 0 = top (v = 1).
  int image_width_ = 0, image_height_ = 0;
  std::vector<float> texels_;
};

struct CompiledMaterial {
  CompiledTexture texture;
  Eigen::Vector3f specular;
  float shininess;
  bool has_specular;
  CompiledMaterial(const MaterialDesc& m)
      : texture(m.texture, m.diffuse),
        specular(m.specular.cast<float>()),
        shininess(static_cast<float>(m.shininess)),
        has_specular(m.specular.maxCoeff() > 0.0) {}
};

// sRGB-style decoding of an 8-bit value to linear (gamma 2.2).
float DecodeGamma(uint8_t v);

}  // namespace mvr::synth
