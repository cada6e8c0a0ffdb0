// Feature extraction: one interface, several backends chosen by FeatureOptions::detector.
//
//   "sift"         our SIFT: Gaussian scale space (optionally from an upsampled first octave),
//                  difference-of-Gaussian extrema refined by a quadratic fit, contrast and edge
//                  rejection, 36-bin orientation histogram, 4x4x8 descriptor (UBC/Lowe layout, as
//                  COLMAP stores it). AVX2/FMA kernels with a scalar fallback.
//   "harris"       multi-scale Harris / Shi-Tomasi corners from the structure tensor, with a
//                  dominant orientation and the SIFT descriptor at the corner's scale.
//   "opencv-sift"  cv::SIFT (OpenCV 4.6), the reference.
//
// Output conventions (FeatureSet, core/features.h), the same for every backend:
//   * x, y in COLMAP's pixel convention: the centre of the upper-left pixel is (0.5, 0.5).
//   * scale = the Gaussian sigma of the detection in input-image pixels (COLMAP's / VLFeat's
//     SCALE; OpenCV's KeyPoint::size is twice this).
//   * orientation in radians in [0, 2*pi), measured from the +x axis towards the +y axis of the
//     image (y points down, so on screen this turns clockwise): the angle atan2(gy, gx) of the
//     dominant gradient. This is COLMAP's (VLFeat's) convention and equals OpenCV's
//     KeyPoint::angle converted to radians.
//   * descriptors: 128 uint8 per keypoint in the UBC (Lowe, SiftGPU, COLMAP database) layout:
//     element 32*row + 8*col + o, row/col the 4x4 spatial cell along the keypoint's y/x axes,
//     o the orientation bin of the gradient angle relative to the keypoint, counted against the
//     orientation direction (the layout OpenCV's SIFT writes too). Values are
//     min(255, round(512 * v)) of the unit-length (clipped at 0.2 and renormalised, or RootSIFT)
//     float descriptor, as COLMAP and OpenCV store them.
//
// Peak threshold semantics: `peak_threshold` is VLFeat's / COLMAP's: the minimum |DoG| of a
// refined extremum for an image scaled to [0, 1]. OpenCV's contrastThreshold is the same test
// multiplied by the number of layers per octave:
//   peak_threshold = contrastThreshold / octave_resolution
// so COLMAP's default 0.02 / 3 = 0.0067 equals OpenCV contrastThreshold 0.02, and OpenCV's
// default 0.04 equals peak_threshold 0.0133 at 3 layers. The edge threshold is the same number
// in all three (the ratio r of principal curvatures; rejected when tr^2/det >= (r+1)^2/r).
#pragma once

#include <string>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"

namespace mvr {

struct FeatureOptions {
  // "sift", "harris" or "opencv-sift".
  std::string detector = "sift";
  // Images whose longer side exceeds this many pixels are scaled down to it (area averaging, the
  // aspect ratio kept) before extraction, and the keypoints are reported in the full image's
  // coordinates (x, y and scale scaled back): COLMAP's max_image_size and its default. Bounds the
  // time and the scale-space memory per image on 12-45 MP photos. <= 0: never scaled.
  int max_image_size = 3200;
  // Feature budget: at most this many keypoints (the strongest, spread over the image by grid
  // bucketing); <= 0 keeps all. Counted after orientations, so it is a hard limit.
  int max_features = 8192;
  // Normalise descriptors as RootSIFT (L1, square root) instead of L2 with clipping.
  bool root_sift = false;
  // One keypoint per detection with orientation 0 (no rotation invariance).
  bool upright = false;
  // At most this many orientations (histogram peaks >= 0.8 of the highest) per detection.
  int max_orientations = 2;
  // Threads inside one image (rows of the blurs, descriptors); 1 = single-threaded. The batch
  // driver threads across images instead and runs each image single-threaded.
  int num_threads = 1;
  // Use the AVX2/FMA kernels when the CPU has them (false forces the scalar fallback).
  bool use_simd = true;
  // With use_simd: the AVX-512 convolutions where the CPU has them (same results as AVX2).
  bool use_avx512 = true;

  // --- SIFT scale space (sift and opencv-sift) ------------------------------------------------
  // Number of octaves; <= 0: as many as OpenCV builds (round(log2(min side of the first octave))
  // - 2 - first_octave, at least 1).
  int num_octaves = 4;
  // DoG levels per octave in which extrema are searched (OpenCV's nOctaveLayers).
  int octave_resolution = 3;
  // -1: start from the image upsampled by 2 (finds small blobs; COLMAP's and OpenCV's default);
  // 0: start at the input resolution. (opencv-sift always upsamples: OpenCV 4.6 has no switch.)
  int first_octave = -1;
  // VLFeat/COLMAP semantics, see the header comment (OpenCV: contrastThreshold / layers).
  double peak_threshold = 0.02 / 3.0;
  // An image with fewer keypoints than min_features (sift, opencv-sift) is extracted again at
  // half the peak threshold, at most max_peak_threshold_halvings times (<= 0: never). Our sift
  // gets the same result from one scale space, searched once at the lowest threshold needed.
  int min_features = 0;
  int max_peak_threshold_halvings = 3;
  // Principal-curvature ratio above which a DoG extremum on an edge is rejected.
  double edge_threshold = 10.0;
  // Blur of the first octave's base level (OpenCV's sigma) and assumed blur of the input.
  double sigma = 1.6;
  double input_sigma = 0.5;

  // --- Harris / Shi-Tomasi ----------------------------------------------------------------
  // "harris" (det - k tr^2) or "shi-tomasi" (smaller eigenvalue of the structure tensor).
  std::string harris_response = "harris";
  double harris_k = 0.04;
  // Gaussian integration scale of the structure tensor, in pixels of a pyramid level.
  double harris_integration_sigma = 1.5;
  // Pre-smoothing of each pyramid level before the gradients.
  double harris_derivative_sigma = 1.0;
  // Pyramid levels (each half the size of the one before).
  int harris_num_levels = 3;
  // A corner is kept if its response is at least this fraction of the level's strongest.
  double harris_threshold = 1e-3;
  // Scale reported for (and descriptor window of) a corner, in pixels of its pyramid level.
  double harris_descriptor_scale = 1.6;

  void Check() const;
};

// Extracts keypoints and descriptors from a grey 8-bit image (channels 1), scaled down first when
// it exceeds max_image_size. Throws OptionError for bad options and InputError for an image that
// is not grey; an image too small or too flat for any feature gives an empty FeatureSet (not an
// error).
FeatureSet ExtractFeatures(const BitmapU8& gray, const FeatureOptions& options);

// Threads OpenCV may use inside the opencv-sift backend (cv::setNumThreads: process-wide). For
// benchmarks and timings that compare single-threaded extraction.
void SetOpenCvNumThreads(int num_threads);

}  // namespace mvr
