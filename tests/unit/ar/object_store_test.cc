#include <gtest/gtest.h>

#include <cmath>

#include "enode/ar/object_store.h"

namespace dslam::enode {
namespace {

TEST(ArObjectStore, NumbersColoursAndEditsOnlyItsOwnLiveObjects) {
  ArObjectStore store(3);
  common::VirtualObject cube;
  cube.id = 99;        // whatever the caller put there: the store decides
  cube.owner = 7;
  cube.removed = true;
  cube.size = 0.1;
  const uint64_t first = store.Add(cube).id;
  const common::VirtualObject second = store.Add(cube);
  EXPECT_EQ(first, (uint64_t{3} << 32) | 0);
  EXPECT_EQ(second.id, (uint64_t{3} << 32) | 1);
  EXPECT_EQ(second.owner, 3u);
  EXPECT_FALSE(second.removed);
  EXPECT_EQ(second.rgba, 0xff8020ffu);  // odd node ids: orange
  EXPECT_EQ(ArObjectStore(2).Add(cube).rgba, 0x2080ffffu);

  auto bigger = store.Resize(second.id, 2.0);
  ASSERT_TRUE(bigger.ok()) << bigger.message();
  EXPECT_DOUBLE_EQ(bigger->size, 0.2);
  EXPECT_FALSE(store.Resize(second.id, 0.0).ok());
  EXPECT_FALSE(store.Resize(second.id, std::nan("")).ok());
  EXPECT_FALSE(store.Remove(uint64_t{4} << 32).ok());  // another node's
  ASSERT_TRUE(store.Remove(first).ok());
  EXPECT_FALSE(store.Remove(first).ok());  // removed already
  EXPECT_FALSE(store.Resize(first, 2.0).ok());
  EXPECT_TRUE(store.RemoveAt(1).ok());
  EXPECT_FALSE(store.RemoveAt(2).ok());
  EXPECT_FALSE(store.RemoveAt(-1).ok());
  ASSERT_EQ(store.objects().size(), 2u);  // removed objects stay, flagged, for the peers
  EXPECT_TRUE(store.objects()[0].removed && store.objects()[1].removed);
}

}  // namespace
}  // namespace dslam::enode
