// A randomised kd-forest over float descriptor rows (SIFT, squared L2) for approximate
// k-nearest-neighbour search: best-bin-first over all trees with one shared branch queue
// and a fixed budget of distance computations. The trees search descriptors rounded to
// bytes (OpenCV's SIFT values are whole numbers in 0..255 already), stored contiguously
// per leaf. Points are added incrementally (pushed into the leaves of the existing trees,
// leaves split when they overflow) and the trees are rebuilt from scratch once the forest
// has grown by `rebuild_threshold` since the last build, so they stay balanced.
//
// Deterministic: split dimensions are drawn from a generator seeded by the options, so the
// same sequence of Add() calls gives the same trees and the same answers.
//
// Threads: Add() needs exclusive access; concurrent Search() calls are safe (const), each
// with its own KdForestScratch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

namespace dslam::common {

struct KdForestOptions {
  int trees = 4;
  int leaf_size = 12;  // leaves are built with at most this many points, split at twice
  uint32_t seed = 1;
  double rebuild_threshold = 2.0;  // rebuild when size >= threshold x size at the last build
};

// Per-thread search state, reused between queries so a query allocates nothing.
struct KdForestScratch {
  struct Branch {
    float min_dist_sq;  // FLANN's estimate: the squared cut distances along the path
    int32_t tree;
    int32_t node;
  };
  std::vector<Branch> heap;     // branches not taken, closest first (binary min-heap)
  std::vector<uint32_t> seen;   // open-addressing set of the points already checked
  std::vector<int32_t> dist_sq;  // the k best so far (on bytes), closest first
  std::vector<uint32_t> index;
  std::vector<int16_t> code;     // the query rounded to bytes
};

class KdForest {
 public:
  KdForest(int dims, const KdForestOptions& options);

  // Appends `n` rows of `dims()` floats (copied, rounded to bytes); their indices are
  // size() .. size() + n - 1.
  void Add(const float* rows, size_t n);

  // Up to `k` nearest neighbours of `query`, closest first (ties: lower index first), written
  // to `indices` and `dist_sq` (squared L2 between the rows rounded to bytes, exact for
  // OpenCV's SIFT); returns how many were found (k unless the forest is smaller).
  // `checks` bounds the distance computations (leaves are checked whole, the search goes on
  // until k neighbours are known); checks < 0 = exact (linear scan).
  int Search(const float* query, int k, int checks, KdForestScratch* scratch, uint32_t* indices,
             float* dist_sq) const;

  size_t size() const { return size_; }
  int dims() const { return dims_; }

 private:
  // A leaf's points live in a chain of fixed-size buckets (usually one), their bytes
  // contiguous, so checking a leaf reads one block of memory.
  struct Node {
    int32_t left;   // internal: children; leaf: left = -1, right = first bucket
    int32_t right;
    int32_t dim;
    float cut;
    bool leaf() const { return left < 0; }
  };
  struct Bucket {
    int32_t count = 0;
    int32_t next = -1;  // the chain goes on (only for points that cannot be split)
  };
  struct Tree {
    std::vector<Node> nodes;  // nodes[0] is the root
    std::vector<Bucket> buckets;
    std::vector<uint32_t> points;  // bucket b: points[b * capacity ...]
    std::vector<uint8_t> codes;    // and their bytes
    std::vector<int32_t> free;     // buckets to reuse
  };

  const uint8_t* Code(size_t i) const { return &codes_[i * static_cast<size_t>(dims_)]; }
  void Rebuild();
  bool ChooseSplit(const uint32_t* points, size_t n, int32_t* dim, float* cut);
  // Makes `node` a subtree over `points` (reordered): split until leaves hold leaf_size.
  void Build(Tree* tree, int32_t node, uint32_t* points, size_t n);
  void MakeLeaf(Tree* tree, int32_t node, const uint32_t* points, size_t n);
  int32_t NewBucket(Tree* tree);
  void Insert(Tree* tree, uint32_t point);

  int dims_;
  int capacity_;  // points per bucket: 2 x leaf_size
  KdForestOptions options_;
  std::mt19937 rng_;
  std::vector<uint8_t> codes_;  // every row rounded to bytes (saturated)
  size_t size_ = 0;
  size_t built_size_ = 0;
  std::vector<Tree> trees_;
};

// Squared L2 distance between two rows of `dims` floats.
float SquaredL2(const float* a, const float* b, int dims);

}  // namespace dslam::common
