#include "common/features/keyframe_database.h"

#include <algorithm>
#include <limits>
#include <unordered_map>

#include <flann/flann.hpp>

#include "common/features/kd_forest.h"

namespace dslam::common {
namespace {

// One FLANN index over the descriptor rows of many keyframes. FLANN keeps pointers to the
// rows it indexes, so the blocks passed to Add() must outlive the table (the database owns
// them and never moves their data).
template <typename Distance>
class FlannTable {
 public:
  using Element = typename Distance::ElementType;
  using DistanceType = typename Distance::ResultType;

  FlannTable(flann::IndexParams params, float rebuild_threshold)
      : params_(std::move(params)), rebuild_threshold_(rebuild_threshold) {}

  void Add(const cv::Mat& block) {
    CHECK(block.isContinuous());
    // FLANN's randomised trees draw from std::rand: seed it so a database's trees depend
    // only on its own history (deterministic tests). std::rand is process-global.
    flann::seed_random(static_cast<unsigned int>(size() + 1));
    flann::Matrix<Element> m(const_cast<Element*>(block.ptr<Element>()), block.rows, block.cols);
    if (!index_) {
      index_ = std::make_unique<flann::Index<Distance>>(m, params_);
      index_->buildIndex();
    } else {
      index_->addPoints(m, rebuild_threshold_);
    }
  }

  size_t size() const { return index_ ? index_->size() : 0; }

  // k nearest neighbours of every query row; missing entries have index SIZE_MAX.
  void Search(const cv::Mat& queries, int k, int checks, std::vector<size_t>* indices,
              std::vector<DistanceType>* distances) const {
    indices->assign(static_cast<size_t>(queries.rows) * k, std::numeric_limits<size_t>::max());
    distances->assign(indices->size(), std::numeric_limits<DistanceType>::max());
    if (!index_ || queries.rows == 0) return;
    cv::Mat q = queries.isContinuous() ? queries : queries.clone();
    flann::Matrix<Element> qm(const_cast<Element*>(q.ptr<Element>()), q.rows, q.cols);
    flann::Matrix<size_t> im(indices->data(), q.rows, k);
    flann::Matrix<DistanceType> dm(distances->data(), q.rows, k);
    flann::SearchParams sp(checks);
    sp.cores = 1;
    index_->knnSearch(qm, im, dm, k, sp);
  }

 private:
  flann::IndexParams params_;
  float rebuild_threshold_;
  std::unique_ptr<flann::Index<Distance>> index_;
};

// SIFT: our own randomised kd-forest (deterministic, allocation-free queries).
class SiftTable {
 public:
  using DistanceType = float;  // squared L2, as FLANN's L2

  explicit SiftTable(const KdForestOptions& options) : forest_(128, options) {}

  void Add(const cv::Mat& block) {
    CHECK(block.isContinuous());
    forest_.Add(block.ptr<float>(), static_cast<size_t>(block.rows));
  }

  size_t size() const { return forest_.size(); }

  // k nearest neighbours of every query row; missing entries have index SIZE_MAX.
  void Search(const cv::Mat& queries, int k, int checks, std::vector<size_t>* indices,
              std::vector<DistanceType>* distances) const {
    indices->assign(static_cast<size_t>(queries.rows) * k, std::numeric_limits<size_t>::max());
    distances->assign(indices->size(), std::numeric_limits<DistanceType>::max());
    if (forest_.size() == 0 || queries.rows == 0) return;
    KdForestScratch scratch;
    std::vector<uint32_t> idx(k);
    for (int q = 0; q < queries.rows; ++q) {
      const int n = forest_.Search(queries.ptr<float>(q), k, checks, &scratch, idx.data(),
                                   distances->data() + static_cast<size_t>(q) * k);
      for (int j = 0; j < n; ++j) (*indices)[static_cast<size_t>(q) * k + j] = idx[j];
    }
  }

 private:
  KdForest forest_;
};

using OrbTable = FlannTable<flann::Hamming<unsigned char>>;

}  // namespace

struct KeyframeDatabase::Impl {
  KeyframeDatabaseOptions options;
  std::vector<cv::Mat> blocks;   // ORB: descriptor blocks FLANN indexes (owned, continuous)
  std::vector<KeyframeId> ids;   // keyframe per slot
  std::unordered_map<KeyframeId, size_t> slot_of;
  std::vector<uint32_t> owner;   // slot of every indexed row
  std::vector<uint32_t> row;     // row within its keyframe
  std::unique_ptr<SiftTable> sift;
  std::unique_ptr<OrbTable> orb;

  int ExpectedDepth() const { return options.type == DescriptorType::kOrb ? CV_8U : CV_32F; }
  int ExpectedCols() const { return options.type == DescriptorType::kOrb ? 32 : 128; }

  template <typename Table>
  std::vector<KeyframeMatches> QueryTable(const Table& table, const cv::Mat& desc,
                                          int min_matches, const KeyframeId* exclude) const;
};

Status KeyframeDatabaseOptions::Check() const {
  if (type != DescriptorType::kSift && type != DescriptorType::kOrb)
    return Status::Error("keyframe database: type must be SIFT or ORB");
  if (kdtree_trees < 1 || leaf_size < 1 || (checks < 1 && checks != -1))
    return Status::Error(
        "keyframe database: need kdtree_trees >= 1, leaf_size >= 1 and checks >= 1 (or -1)");
  if (lsh_tables < 1 || lsh_key_bits < 1 || lsh_key_bits > 32 || lsh_probe_level < 0)
    return Status::Error("keyframe database: bad LSH settings");
  if (knn < 2) return Status::Error("keyframe database: knn must be >= 2 for the ratio test");
  if (!(ratio > 0.0 && ratio <= 1.0))
    return Status::Error("keyframe database: ratio must be in (0, 1]");
  if (!(rebuild_threshold > 1.0))
    return Status::Error("keyframe database: rebuild_threshold must be > 1");
  return Status::Ok();
}

KeyframeDatabase::KeyframeDatabase(const KeyframeDatabaseOptions& options)
    : impl_(std::make_unique<Impl>()) {
  const Status s = options.Check();
  CHECK(s.ok()) << s.message();
  impl_->options = options;
  const auto rebuild = static_cast<float>(options.rebuild_threshold);
  if (options.type == DescriptorType::kSift) {
    KdForestOptions forest;
    forest.trees = options.kdtree_trees;
    forest.leaf_size = options.leaf_size;
    forest.rebuild_threshold = options.rebuild_threshold;
    impl_->sift = std::make_unique<SiftTable>(forest);
  } else {
    impl_->orb = std::make_unique<OrbTable>(
        flann::LshIndexParams(options.lsh_tables, options.lsh_key_bits, options.lsh_probe_level),
        rebuild);
  }
}

KeyframeDatabase::~KeyframeDatabase() = default;
KeyframeDatabase::KeyframeDatabase(KeyframeDatabase&&) noexcept = default;
KeyframeDatabase& KeyframeDatabase::operator=(KeyframeDatabase&&) noexcept = default;

Status KeyframeDatabase::Add(KeyframeId id, const cv::Mat& descriptors) {
  Impl& d = *impl_;
  if (d.slot_of.count(id)) return Status::Error("keyframe database: " + id.ToString() + " is already present");
  if (!descriptors.empty() &&
      (descriptors.depth() != d.ExpectedDepth() || descriptors.cols != d.ExpectedCols() ||
       descriptors.channels() != 1))
    return Status::Error("keyframe database: descriptors of " + id.ToString() +
                         " do not match the database type");
  const size_t slot = d.ids.size();
  d.ids.push_back(id);
  d.slot_of[id] = slot;
  for (int r = 0; r < descriptors.rows; ++r) {
    d.owner.push_back(static_cast<uint32_t>(slot));
    d.row.push_back(static_cast<uint32_t>(r));
  }
  if (descriptors.rows > 0) {
    if (d.sift) d.sift->Add(descriptors.isContinuous() ? descriptors : descriptors.clone());
    if (d.orb) {
      d.blocks.push_back(descriptors.clone());  // owned and continuous, FLANN points into it
      d.orb->Add(d.blocks.back());
    }
  }
  return Status::Ok();
}

Status KeyframeDatabase::Add(const Keyframe& keyframe) {
  if (keyframe.descriptor_type != impl_->options.type)
    return Status::Error("keyframe database: keyframe " + keyframe.id.ToString() +
                         " has another descriptor type");
  return Add(keyframe.id, keyframe.descriptors);
}

template <typename Table>
std::vector<KeyframeMatches> KeyframeDatabase::Impl::QueryTable(const Table& table,
                                                                const cv::Mat& desc,
                                                                int min_matches,
                                                                const KeyframeId* exclude) const {
  using DistanceType = typename std::remove_reference_t<decltype(table)>::DistanceType;
  const int k = static_cast<int>(std::min<size_t>(options.knn, table.size()));
  std::vector<KeyframeMatches> out;
  if (k == 0) return out;
  std::vector<size_t> idx;
  std::vector<DistanceType> dist;
  table.Search(desc, k, options.checks, &idx, &dist);

  // FLANN's L2 is squared, Hamming is not: compare like with like.
  const bool squared = options.type == DescriptorType::kSift;
  const double ratio = squared ? options.ratio * options.ratio : options.ratio;
  const size_t n_rows = owner.size();
  // best[slot][train row] = (distance, query): one query per train feature, the closest.
  std::vector<std::unordered_map<uint32_t, std::pair<double, int>>> best(ids.size());
  std::vector<std::pair<uint32_t, double>> first_in_slot;  // (slot, distance), per query
  for (int q = 0; q < desc.rows; ++q) {
    const size_t* qi = &idx[static_cast<size_t>(q) * k];
    const DistanceType* qd = &dist[static_cast<size_t>(q) * k];
    int valid = 0;
    while (valid < k && qi[valid] < n_rows) ++valid;
    if (valid == 0) continue;
    // A keyframe absent from the k results beyond its best has its second best no closer
    // than the last neighbour (only when the list is full; else there is none).
    const double bound = valid == k && static_cast<size_t>(k) < n_rows
                             ? static_cast<double>(qd[valid - 1])
                             : std::numeric_limits<double>::infinity();
    first_in_slot.clear();
    for (int j = 0; j < valid; ++j) {
      const uint32_t slot = owner[qi[j]];
      bool seen = false;
      for (const auto& f : first_in_slot) seen |= f.first == slot;
      if (seen) continue;
      const double d1 = static_cast<double>(qd[j]);
      double d2 = bound;
      for (int m = j + 1; m < valid; ++m)
        if (owner[qi[m]] == slot) {
          d2 = static_cast<double>(qd[m]);
          break;
        }
      first_in_slot.emplace_back(slot, d1);
      if (exclude != nullptr && ids[slot] == *exclude) continue;
      if (!(d1 < ratio * d2)) continue;
      auto [it, inserted] = best[slot].try_emplace(row[qi[j]], d1, q);
      if (!inserted && d1 < it->second.first) it->second = {d1, q};
    }
  }
  for (size_t slot = 0; slot < best.size(); ++slot) {
    if (static_cast<int>(best[slot].size()) < min_matches || best[slot].empty()) continue;
    KeyframeMatches km;
    km.id = ids[slot];
    for (const auto& [train, dq] : best[slot]) {
      const float distance = static_cast<float>(squared ? std::sqrt(dq.first) : dq.first);
      km.matches.push_back({dq.second, static_cast<int>(train), distance});
    }
    std::sort(km.matches.begin(), km.matches.end(),
              [](const FeatureMatch& a, const FeatureMatch& b) { return a.query < b.query; });
    out.push_back(std::move(km));
  }
  std::sort(out.begin(), out.end(), [](const KeyframeMatches& a, const KeyframeMatches& b) {
    return a.matches.size() != b.matches.size() ? a.matches.size() > b.matches.size()
                                                : a.id < b.id;
  });
  return out;
}

Result<std::vector<KeyframeMatches>> KeyframeDatabase::Query(const cv::Mat& descriptors,
                                                             int min_matches) const {
  const Impl& d = *impl_;
  if (descriptors.empty()) return std::vector<KeyframeMatches>{};
  if (descriptors.depth() != d.ExpectedDepth() || descriptors.cols != d.ExpectedCols())
    return Status::Error("keyframe database: query descriptors do not match the database type");
  if (d.sift) return d.QueryTable(*d.sift, descriptors, min_matches, nullptr);
  return d.QueryTable(*d.orb, descriptors, min_matches, nullptr);
}

Result<std::vector<KeyframeMatches>> KeyframeDatabase::QueryKeyframe(const Keyframe& keyframe,
                                                                     int min_matches) const {
  const Impl& d = *impl_;
  if (keyframe.descriptor_type != d.options.type)
    return Status::Error("keyframe database: query keyframe has another descriptor type");
  if (keyframe.descriptors.empty()) return std::vector<KeyframeMatches>{};
  if (keyframe.descriptors.depth() != d.ExpectedDepth() ||
      keyframe.descriptors.cols != d.ExpectedCols())
    return Status::Error("keyframe database: query descriptors do not match the database type");
  if (d.sift)
    return d.QueryTable(*d.sift, keyframe.descriptors, min_matches, &keyframe.id);
  return d.QueryTable(*d.orb, keyframe.descriptors, min_matches, &keyframe.id);
}

bool KeyframeDatabase::Contains(KeyframeId id) const { return impl_->slot_of.count(id) > 0; }
size_t KeyframeDatabase::NumKeyframes() const { return impl_->ids.size(); }
size_t KeyframeDatabase::NumDescriptors() const { return impl_->owner.size(); }
const KeyframeDatabaseOptions& KeyframeDatabase::options() const { return impl_->options; }

}  // namespace dslam::common
