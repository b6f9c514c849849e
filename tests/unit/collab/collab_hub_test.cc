// The collaboration thread carries out the AR window's edits exactly as it places scripted
// cubes: one numbering of the node's objects (owner in the high 32 bits), the anchor the
// window named, map observers told, only own cubes removed or resized. Standalone hub: no
// network.
#include <gtest/gtest.h>

#include <future>
#include <mutex>

#include "enode/collab/collab_hub.h"
#include "support/plane_keyframe.h"

namespace dslam::enode {
namespace {

using common::Sim3d;

common::PinholeCamera Camera() { return testing::SmallCamera(); }

// A keyframe of node `node` looking at the plane z = 2 (depth at every 2nd pixel).
common::Keyframe PlaneKeyframe(uint32_t node, uint32_t local, double timestamp_s) {
  return testing::PlaneKeyframe({node, local}, Sim3d(), timestamp_s);
}

ArSurface PlaneSurface(common::KeyframeId id) {
  auto points = std::make_shared<std::vector<Eigen::Vector3d>>();
  for (int y = 0; y < 240; y += 2)
    for (int x = 0; x < 320; x += 2)
      points->push_back(Camera().Unproject(Eigen::Vector2d(x, y)) * 2.0);
  ArSurface s;
  s.keyframe = id;
  s.points_in_kf = points;
  s.camera = Camera();
  return s;
}

class CollabHubArTest : public ::testing::Test {
 protected:
  void StartHub(uint32_t node, std::vector<ArCommand> script = {}) {
    CollabHubOptions o;
    o.node_id = node;
    o.ar_script = std::move(script);
    o.on_map_update = [this](const MapUpdate& u) {
      std::lock_guard<std::mutex> lock(mutex_);
      updates_.push_back(u);
    };
    hub_ = std::make_unique<CollabHub>(o, nullptr);
    ASSERT_TRUE(hub_->Start().ok());
  }
  ArEditResult Edit(ArEdit edit) {
    std::promise<ArEditResult> done;
    hub_->OnArEdit(std::move(edit), [&done](const ArEditResult& r) { done.set_value(r); });
    return done.get_future().get();
  }
  ArEditResult Place(common::KeyframeId on, Eigen::Vector2d pixel) {
    ArEdit e;
    e.surface = PlaneSurface(on);
    e.pixel = pixel;
    return Edit(e);
  }
  MapUpdate LastUpdate() {
    std::lock_guard<std::mutex> lock(mutex_);
    CHECK(!updates_.empty());
    return updates_.back();
  }

  std::unique_ptr<CollabHub> hub_;
  std::mutex mutex_;
  std::vector<MapUpdate> updates_;  // guarded by mutex_
};

TEST_F(CollabHubArTest, PlacesRemovesAndResizesOwnCubes) {
  StartHub(5);
  const common::KeyframeId kf{5, 3};  // still being mapped: the hub has not seen it
  const ArEditResult placed = Place(kf, {200, 90});
  ASSERT_TRUE(placed.status.ok()) << placed.status.message();
  ASSERT_TRUE(placed.object.has_value());
  EXPECT_EQ(placed.object->id, uint64_t{5} << 32);
  EXPECT_EQ(placed.object->owner, 5u);
  EXPECT_EQ(placed.object->anchor, kf);
  EXPECT_NEAR(placed.object->anchor_from_object.translation.z(), 2.0, 1e-6);
  EXPECT_NEAR(placed.object->size, 0.15 * placed.object->anchor_from_object.translation.norm(),
              1e-9);
  // The observers were told before the reply.
  MapUpdate u = LastUpdate();
  EXPECT_EQ(u.reason, MapUpdate::Reason::kObjects);
  ASSERT_EQ(u.objects.size(), 1u);
  EXPECT_EQ(u.objects[0].id, placed.object->id);

  const ArEditResult second = Place(kf, {60, 60});
  ASSERT_TRUE(second.status.ok());
  EXPECT_EQ(second.object->id, (uint64_t{5} << 32) | 1);

  ArEdit resize;
  resize.kind = ArEdit::Kind::kResize;
  resize.object = placed.object->id;
  resize.factor = 1.25;
  const ArEditResult resized = Edit(resize);
  ASSERT_TRUE(resized.status.ok());
  EXPECT_NEAR(resized.object->size, 1.25 * placed.object->size, 1e-12);

  ArEdit remove;
  remove.kind = ArEdit::Kind::kRemove;
  remove.object = second.object->id;
  ASSERT_TRUE(Edit(remove).status.ok());
  EXPECT_FALSE(Edit(remove).status.ok());  // already removed
  u = LastUpdate();
  ASSERT_EQ(u.objects.size(), 2u);
  EXPECT_TRUE(u.objects[1].removed);

  // Not ours, no surface under the cursor, a bad factor: refused, nothing changes.
  ArEdit peer = remove;
  peer.object = uint64_t{6} << 32;
  EXPECT_FALSE(Edit(peer).status.ok());
  ArEdit empty;
  empty.surface = PlaneSurface(kf);
  empty.surface.points_in_kf = std::make_shared<const std::vector<Eigen::Vector3d>>();
  const ArEditResult none = Edit(empty);
  EXPECT_FALSE(none.status.ok());
  EXPECT_NE(none.status.message().find("no mapped surface"), std::string::npos);
  resize.factor = -1;
  EXPECT_FALSE(Edit(resize).status.ok());

  hub_->Finish();
  const std::vector<common::VirtualObject> objects = hub_->Objects();
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_FALSE(objects[0].removed);
  EXPECT_TRUE(objects[1].removed);
  // After Finish an edit is answered at once.
  const ArEditResult late = Place(kf, {200, 90});
  EXPECT_FALSE(late.status.ok());
  EXPECT_NE(late.status.message().find("stopped"), std::string::npos);
}

// Scripted and clicked cubes are one list: ids never collide, the same colour per owner.
TEST_F(CollabHubArTest, ScriptedAndClickedCubesShareOneNumbering) {
  ArCommand c;
  c.time_s = 0;
  c.u = 160;
  c.v = 120;
  StartHub(3, {c});
  hub_->OnOwnKeyframe(std::make_shared<const common::Keyframe>(PlaneKeyframe(3, 0, 10.0)));
  const ArEditResult clicked = Place({3, 1}, {100, 100});
  ASSERT_TRUE(clicked.status.ok());
  hub_->Finish();
  const std::vector<common::VirtualObject> objects = hub_->Objects();
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_EQ(objects[0].id, uint64_t{3} << 32);
  EXPECT_EQ(objects[0].anchor, (common::KeyframeId{3, 0}));
  EXPECT_EQ(objects[1].id, (uint64_t{3} << 32) | 1);
  EXPECT_EQ(objects[1].anchor, (common::KeyframeId{3, 1}));
  EXPECT_EQ(objects[0].rgba, objects[1].rgba);
  EXPECT_EQ(objects[1].owner, 3u);
  // Map updates carry the objects: the own keyframe's update had the scripted cube.
  std::lock_guard<std::mutex> lock(mutex_);
  ASSERT_FALSE(updates_.empty());
  EXPECT_EQ(updates_.front().reason, MapUpdate::Reason::kOwnKeyframe);
  EXPECT_EQ(updates_.front().objects.size(), 1u);
}

}  // namespace
}  // namespace dslam::enode
