#include "common/features/kd_forest.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include <glog/logging.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dslam::common {
namespace {

constexpr int kSplitSample = 100;   // points sampled to choose a split (as FLANN)
constexpr int kSplitCandidates = 5;  // split dimension drawn among the most spread ones

uint32_t HashSlot(uint32_t i, uint32_t mask) { return (i * 2654435761u) & mask; }

// The points already checked in one query (several trees reach the same points).
class SeenSet {
 public:
  SeenSet(std::vector<uint32_t>* table, size_t expected) : table_(*table) {
    size_t cap = 64;
    while (cap < 2 * expected) cap *= 2;
    table_.assign(cap, kEmpty);
    mask_ = static_cast<uint32_t>(cap - 1);
  }
  // True when `i` was not in the set (and adds it).
  bool Insert(uint32_t i) {
    if (2 * (count_ + 1) > table_.size()) Grow();
    uint32_t s = HashSlot(i, mask_);
    while (table_[s] != kEmpty) {
      if (table_[s] == i) return false;
      s = (s + 1) & mask_;
    }
    table_[s] = i;
    ++count_;
    return true;
  }

 private:
  static constexpr uint32_t kEmpty = std::numeric_limits<uint32_t>::max();
  void Grow() {
    std::vector<uint32_t> old;
    old.swap(table_);
    table_.assign(old.size() * 2, kEmpty);
    mask_ = static_cast<uint32_t>(table_.size() - 1);
    for (uint32_t v : old) {
      if (v == kEmpty) continue;
      uint32_t s = HashSlot(v, mask_);
      while (table_[s] != kEmpty) s = (s + 1) & mask_;
      table_[s] = v;
    }
  }
  std::vector<uint32_t>& table_;
  uint32_t mask_ = 0;
  size_t count_ = 0;
};

// The k best (squared distance, index) pairs seen so far, closest first.
class KBest {
 public:
  KBest(int k, std::vector<int32_t>* dist, std::vector<uint32_t>* index)
      : k_(k), dist_(*dist), index_(*index) {
    dist_.resize(k);
    index_.resize(k);
  }
  bool full() const { return n_ == k_; }
  int size() const { return n_; }
  int32_t worst() const { return full() ? dist_[k_ - 1] : std::numeric_limits<int32_t>::max(); }
  void Add(uint32_t i, int32_t d) {
    if (full() && !(d < dist_[k_ - 1])) return;
    int pos = full() ? k_ - 1 : n_++;
    // Ties keep the lower index first, so the answer does not depend on the visiting order.
    while (pos > 0 && (d < dist_[pos - 1] || (d == dist_[pos - 1] && i < index_[pos - 1]))) {
      dist_[pos] = dist_[pos - 1];
      index_[pos] = index_[pos - 1];
      --pos;
    }
    dist_[pos] = d;
    index_[pos] = i;
  }

 private:
  int k_;
  int n_ = 0;
  std::vector<int32_t>& dist_;
  std::vector<uint32_t>& index_;
};

uint8_t ToByte(float v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.f, 255.f)));
}

// Squared L2 between a query (bytes widened to int16) and a row of bytes; may stop early,
// returning a partial sum, once the sum exceeds `bound`.
int32_t SquaredL2Bytes(const int16_t* q, const uint8_t* r, int dims, int32_t bound) {
  int i = 0;
  int32_t sum = 0;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  for (; i + 32 <= dims; i += 32) {
    __m128i acc = _mm_setzero_si128();
    for (int j = 0; j < 32; j += 16) {
      const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r + i + j));
      const __m128i d0 = _mm_sub_epi16(
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(q + i + j)), _mm_unpacklo_epi8(b, zero));
      const __m128i d1 =
          _mm_sub_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(q + i + j + 8)),
                        _mm_unpackhi_epi8(b, zero));
      acc = _mm_add_epi32(acc, _mm_add_epi32(_mm_madd_epi16(d0, d0), _mm_madd_epi16(d1, d1)));
    }
    acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(1, 0, 3, 2)));
    acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(2, 3, 0, 1)));
    sum += _mm_cvtsi128_si32(acc);
    if (sum > bound) return sum;
  }
#endif
  for (; i < dims; ++i) {
    const int32_t d = q[i] - r[i];
    sum += d * d;
  }
  return sum;
}

bool BranchAfter(const KdForestScratch::Branch& a, const KdForestScratch::Branch& b) {
  return a.min_dist_sq > b.min_dist_sq;
}

}  // namespace

float SquaredL2(const float* a, const float* b, int dims) {
  float sum = 0.f;
  for (int i = 0; i < dims; ++i) {
    const float d = a[i] - b[i];
    sum += d * d;
  }
  return sum;
}

KdForest::KdForest(int dims, const KdForestOptions& options)
    : dims_(dims), capacity_(2 * options.leaf_size), options_(options), rng_(options.seed) {
  CHECK_GT(dims, 0);
  CHECK_GE(options.trees, 1);
  CHECK_GE(options.leaf_size, 1);
  CHECK_GT(options.rebuild_threshold, 1.0);
}

void KdForest::Add(const float* rows, size_t n) {
  if (n == 0) return;
  CHECK_LE(size_ + n, static_cast<size_t>(std::numeric_limits<int32_t>::max()));
  const size_t values = n * static_cast<size_t>(dims_);
  codes_.reserve(codes_.size() + values);
  for (size_t i = 0; i < values; ++i) codes_.push_back(ToByte(rows[i]));
  const size_t first = size_;
  size_ += n;
  if (static_cast<double>(size_) >= options_.rebuild_threshold * static_cast<double>(built_size_)) {
    Rebuild();
    return;
  }
  for (Tree& tree : trees_)
    for (size_t i = first; i < size_; ++i) Insert(&tree, static_cast<uint32_t>(i));
}

void KdForest::Rebuild() {
  trees_.assign(options_.trees, Tree{});
  std::vector<uint32_t> points(size_);
  for (Tree& tree : trees_) {
    std::iota(points.begin(), points.end(), 0u);
    tree.nodes.push_back(Node{-1, -1, 0, 0.f});
    Build(&tree, 0, points.data(), points.size());
  }
  built_size_ = size_;
}

void KdForest::Build(Tree* tree, int32_t root, uint32_t* all, size_t all_n) {
  struct Todo {
    int32_t node;
    uint32_t* points;
    size_t n;
  };
  std::vector<Todo> todo = {{root, all, all_n}};
  while (!todo.empty()) {
    const Todo t = todo.back();
    todo.pop_back();
    int32_t dim = 0;
    float cut = 0.f;
    uint32_t* mid = t.points;
    if (static_cast<int>(t.n) > options_.leaf_size && ChooseSplit(t.points, t.n, &dim, &cut))
      mid = std::partition(t.points, t.points + t.n,
                           [&](uint32_t p) { return static_cast<float>(Code(p)[dim]) < cut; });
    const auto left_n = static_cast<size_t>(mid - t.points);
    if (left_n == 0 || left_n == t.n) {  // small enough, or cannot be split
      MakeLeaf(tree, t.node, t.points, t.n);
      continue;
    }
    const auto left = static_cast<int32_t>(tree->nodes.size());
    tree->nodes.push_back(Node{-1, -1, 0, 0.f});
    tree->nodes.push_back(Node{-1, -1, 0, 0.f});
    tree->nodes[t.node] = Node{left, left + 1, dim, cut};
    todo.push_back({left + 1, mid, t.n - left_n});
    todo.push_back({left, t.points, left_n});
  }
}

int32_t KdForest::NewBucket(Tree* tree) {
  if (!tree->free.empty()) {
    const int32_t b = tree->free.back();
    tree->free.pop_back();
    tree->buckets[b] = Bucket{};
    return b;
  }
  const auto b = static_cast<int32_t>(tree->buckets.size());
  tree->buckets.emplace_back();
  tree->points.resize(tree->points.size() + capacity_);
  tree->codes.resize(tree->codes.size() + static_cast<size_t>(capacity_) * dims_);
  return b;
}

void KdForest::MakeLeaf(Tree* tree, int32_t node, const uint32_t* points, size_t n) {
  int32_t bucket = NewBucket(tree);
  tree->nodes[node] = Node{-1, bucket, 0, 0.f};
  for (size_t i = 0; i < n; ++i) {
    if (tree->buckets[bucket].count == capacity_) {
      const int32_t next = NewBucket(tree);
      tree->buckets[bucket].next = next;
      bucket = next;
    }
    const size_t slot = static_cast<size_t>(bucket) * capacity_ + tree->buckets[bucket].count++;
    tree->points[slot] = points[i];
    std::copy(Code(points[i]), Code(points[i]) + dims_, &tree->codes[slot * dims_]);
  }
}

bool KdForest::ChooseSplit(const uint32_t* points, size_t n, int32_t* dim, float* cut) {
  // Mean and variance per dimension over an evenly spaced sample.
  const size_t step = std::max<size_t>(1, n / kSplitSample);
  std::vector<double> mean(dims_, 0.0), sq(dims_, 0.0);
  size_t count = 0;
  for (size_t p = 0; p < n; p += step, ++count) {
    const uint8_t* r = Code(points[p]);
    for (int d = 0; d < dims_; ++d) {
      mean[d] += r[d];
      sq[d] += static_cast<double>(r[d]) * r[d];
    }
  }
  std::vector<std::pair<double, int>> spread(dims_);
  for (int d = 0; d < dims_; ++d) {
    mean[d] /= static_cast<double>(count);
    spread[d] = {sq[d] / static_cast<double>(count) - mean[d] * mean[d], d};
  }
  const int top = std::min(kSplitCandidates, dims_);
  std::partial_sort(spread.begin(), spread.begin() + top, spread.end(),
                    [](const auto& a, const auto& b) {
                      return a.first != b.first ? a.first > b.first : a.second < b.second;
                    });
  int candidates = top;
  while (candidates > 0 && !(spread[candidates - 1].first > 1e-9)) --candidates;
  if (candidates == 0) return false;  // the sample has no spread
  const int chosen = spread[std::uniform_int_distribution<int>(0, candidates - 1)(rng_)].second;
  *dim = chosen;
  *cut = static_cast<float>(mean[chosen]);
  return true;
}

void KdForest::Insert(Tree* tree, uint32_t point) {
  const uint8_t* r = Code(point);
  int32_t node = 0;
  while (!tree->nodes[node].leaf()) {
    const Node& n = tree->nodes[node];
    node = static_cast<float>(r[n.dim]) < n.cut ? n.left : n.right;
  }
  int32_t bucket = tree->nodes[node].right;
  while (tree->buckets[bucket].next >= 0) bucket = tree->buckets[bucket].next;
  if (tree->buckets[bucket].count < capacity_) {
    const size_t slot = static_cast<size_t>(bucket) * capacity_ + tree->buckets[bucket].count++;
    tree->points[slot] = point;
    std::copy(r, r + dims_, &tree->codes[slot * dims_]);
    return;
  }
  // Full: rebuild this leaf as a subtree over its points and the new one.
  std::vector<uint32_t> points;
  for (int32_t b = tree->nodes[node].right; b >= 0; b = tree->buckets[b].next) {
    const uint32_t* p = &tree->points[static_cast<size_t>(b) * capacity_];
    points.insert(points.end(), p, p + tree->buckets[b].count);
    tree->free.push_back(b);
  }
  points.push_back(point);
  Build(tree, node, points.data(), points.size());
}

int KdForest::Search(const float* query, int k, int checks, KdForestScratch* scratch,
                     uint32_t* indices, float* dist_sq) const {
  k = static_cast<int>(std::min<size_t>(std::max(k, 0), size_));
  if (k == 0) return 0;
  KBest best(k, &scratch->dist_sq, &scratch->index);
  scratch->code.resize(dims_);
  const int16_t* q = scratch->code.data();
  for (int d = 0; d < dims_; ++d) scratch->code[d] = ToByte(query[d]);
  if (checks < 0 || trees_.empty()) {
    for (size_t i = 0; i < size_; ++i)
      best.Add(static_cast<uint32_t>(i), SquaredL2Bytes(q, Code(i), dims_, best.worst()));
  } else {
    std::vector<KdForestScratch::Branch>& heap = scratch->heap;
    heap.clear();
    const bool many_trees = trees_.size() > 1;
    SeenSet seen(&scratch->seen,
                 many_trees ? static_cast<size_t>(checks) + 2u * capacity_ : 0);
    int checked = 0;
    // Down from `node` to a leaf, queueing the branches not taken; then check the leaf.
    auto descend = [&](int32_t t, int32_t node, float min_dist_sq) {
      const Tree& tree = trees_[t];
      while (!tree.nodes[node].leaf()) {
        const Node& n = tree.nodes[node];
        const float diff = static_cast<float>(q[n.dim]) - n.cut;
        int32_t near = n.right, far = n.left;
        if (diff < 0.f) std::swap(near, far);
        heap.push_back({min_dist_sq + diff * diff, t, far});
        std::push_heap(heap.begin(), heap.end(), BranchAfter);
        node = near;
      }
      for (int32_t b = tree.nodes[node].right; b >= 0; b = tree.buckets[b].next) {
        const size_t base = static_cast<size_t>(b) * capacity_;
        const int count = tree.buckets[b].count;
        for (int j = 0; j < count; ++j) {
          const uint32_t p = tree.points[base + j];
          if (many_trees && !seen.Insert(p)) continue;
          best.Add(p, SquaredL2Bytes(q, &tree.codes[(base + j) * dims_], dims_, best.worst()));
          ++checked;
        }
      }
    };
    for (int32_t t = 0; t < static_cast<int32_t>(trees_.size()); ++t) descend(t, 0, 0.f);
    while (!heap.empty() && (checked < checks || !best.full())) {
      const KdForestScratch::Branch b = heap.front();
      std::pop_heap(heap.begin(), heap.end(), BranchAfter);
      heap.pop_back();
      if (best.full() && b.min_dist_sq >= static_cast<float>(best.worst())) break;
      descend(b.tree, b.node, b.min_dist_sq);
    }
  }
  for (int i = 0; i < best.size(); ++i) {
    indices[i] = scratch->index[i];
    dist_sq[i] = static_cast<float>(scratch->dist_sq[i]);
  }
  return best.size();
}

}  // namespace dslam::common
