// Image retrieval for pair selection: a vocabulary of visual words learnt from the images' own
// descriptors (seeded k-means; the assignment step runs on the exact brute-force matcher's
// kernels), a TF-IDF weighted bag of words per image, and for every image its most similar
// images (cosine similarity of the bags, through an inverted file).
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/features.h"

namespace mvr {

struct RetrievalOptions {
  // Number of visual words; 0 = automatic: about one word per 60 training descriptors, in
  // [64, 4096].
  int num_words = 0;
  int max_training_descriptors = 60000;  // sampled evenly over the images (seeded)
  int kmeans_iterations = 8;
  int num_neighbors = 12;  // most similar images kept per image
  uint64_t random_seed = 0;
  void Check() const;
};

// Visual words as uint8 centroids (one per row).
class VisualVocabulary {
 public:
  VisualVocabulary() = default;
  // Seeded k-means over a sample of the descriptors of all sets.
  static VisualVocabulary Build(const std::vector<const FeatureDescriptors*>& sets,
                                const RetrievalOptions& options);
  int num_words() const { return static_cast<int>(centroids_.rows()); }
  const FeatureDescriptors& centroids() const { return centroids_; }
  // The nearest word of every descriptor (exact).
  std::vector<int> Assign(const FeatureDescriptors& descriptors) const;

 private:
  FeatureDescriptors centroids_;
};

struct RetrievalNeighbor {
  int image = -1;      // index into the sets
  double score = 0.0;  // cosine similarity of the TF-IDF bags, in [0, 1]
};

struct RetrievalResult {
  int num_words = 0;
  // For every image, its num_neighbors most similar other images, best first.
  std::vector<std::vector<RetrievalNeighbor>> neighbors;
};

// Builds the vocabulary from the sets themselves and ranks every image's neighbours.
RetrievalResult RetrieveSimilarImages(const std::vector<const FeatureDescriptors*>& sets,
                                      const RetrievalOptions& options);

}  // namespace mvr
