// ToProto/FromProto of pose graphs, virtual objects, commands and map transfers.
#include <cmath>

#include "common/wire/proto_convert.h"

namespace dslam::common {
namespace {

constexpr int kInformationUpper = 28;  // upper triangle of a 7x7 matrix

void InformationToProto(const Matrix7d& m, proto::PoseGraphEdge* out) {
  for (int r = 0; r < 7; ++r)
    for (int c = r; c < 7; ++c) out->add_information_upper(m(r, c));
}

Status InformationFromProto(const proto::PoseGraphEdge& in, Matrix7d* m) {
  if (in.information_upper_size() != kInformationUpper)
    return Status::Error("edge information must have 28 values (7x7 upper triangle)");
  int k = 0;
  for (int r = 0; r < 7; ++r) {
    for (int c = r; c < 7; ++c) {
      const double v = in.information_upper(k++);
      if (!std::isfinite(v)) return Status::Error("edge information not finite");
      (*m)(r, c) = (*m)(c, r) = v;
    }
  }
  return Status::Ok();
}

}  // namespace

void ToProto(const PoseGraph& in, proto::PoseGraph* out) {
  out->set_node(in.node);
  out->set_revision(in.revision);
  out->mutable_vertices()->Reserve(static_cast<int>(in.vertices.size()));
  for (const PoseGraphVertex& v : in.vertices) {
    proto::PoseGraphVertex* p = out->add_vertices();
    p->set_id(v.id.Packed());
    ToProto(v.map_from_kf, p->mutable_map_from_kf());
  }
  out->mutable_edges()->Reserve(static_cast<int>(in.edges.size()));
  for (const PoseGraphEdge& e : in.edges) {
    proto::PoseGraphEdge* p = out->add_edges();
    p->set_from(e.from.Packed());
    p->set_to(e.to.Packed());
    ToProto(e.from_from_to, p->mutable_from_from_to());
    InformationToProto(e.information, p);
  }
}

Status FromProto(const proto::PoseGraph& in, PoseGraph* out) {
  PoseGraph g;
  DSLAM_RETURN_IF_ERROR(CheckNodeId(in.node(), "pose graph"));
  g.node = in.node();
  g.revision = in.revision();
  g.vertices.resize(in.vertices_size());
  for (int i = 0; i < in.vertices_size(); ++i) {
    const std::string where = "pose graph vertex " + std::to_string(i);
    DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(in.vertices(i).id(), &g.vertices[i].id)
                              .WithContext(where));
    DSLAM_RETURN_IF_ERROR(
        FromProto(in.vertices(i).map_from_kf(), &g.vertices[i].map_from_kf).WithContext(where));
  }
  g.edges.resize(in.edges_size());
  for (int i = 0; i < in.edges_size(); ++i) {
    const std::string where = "pose graph edge " + std::to_string(i);
    const proto::PoseGraphEdge& p = in.edges(i);
    PoseGraphEdge& e = g.edges[i];
    DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(p.from(), &e.from).WithContext(where));
    DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(p.to(), &e.to).WithContext(where));
    DSLAM_RETURN_IF_ERROR(FromProto(p.from_from_to(), &e.from_from_to).WithContext(where));
    DSLAM_RETURN_IF_ERROR(InformationFromProto(p, &e.information).WithContext(where));
  }
  *out = std::move(g);
  return Status::Ok();
}

void ToProto(const VirtualObject& in, proto::VirtualObject* out) {
  out->set_id(in.id);
  out->set_owner(in.owner);
  out->set_anchor(in.anchor.Packed());
  ToProto(in.anchor_from_object, out->mutable_anchor_from_object());
  out->set_size(in.size);
  out->set_rgba(in.rgba);
  out->set_removed(in.removed);
}

Status FromProto(const proto::VirtualObject& in, VirtualObject* out) {
  VirtualObject o;
  DSLAM_RETURN_IF_ERROR(CheckNodeId(in.owner(), "virtual object owner"));
  if ((in.id() >> 32) != in.owner())
    return Status::Error("virtual object id does not carry its owner in the high 32 bits");
  DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(in.anchor(), &o.anchor).WithContext("virtual object"));
  DSLAM_RETURN_IF_ERROR(
      FromProto(in.anchor_from_object(), &o.anchor_from_object).WithContext("virtual object"));
  if (!std::isfinite(in.size()) || !(in.size() > 0))
    return Status::Error("virtual object size must be finite and > 0");
  o.id = in.id();
  o.owner = in.owner();
  o.size = in.size();
  o.rgba = in.rgba();
  o.removed = in.removed();
  *out = o;
  return Status::Ok();
}

void ToProto(const LoopClosureCommand& in, proto::LoopClosureCommand* out) {
  out->set_a(in.a.Packed());
  out->set_b(in.b.Packed());
  ToProto(in.a_from_b, out->mutable_a_from_b());
  out->set_inliers(in.inliers);
}

Status FromProto(const proto::LoopClosureCommand& in, LoopClosureCommand* out) {
  LoopClosureCommand c;
  DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(in.a(), &c.a).WithContext("loop closure a"));
  DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(in.b(), &c.b).WithContext("loop closure b"));
  DSLAM_RETURN_IF_ERROR(FromProto(in.a_from_b(), &c.a_from_b).WithContext("loop closure"));
  if (in.inliers() < 0) return Status::Error("loop closure inliers < 0");
  c.inliers = in.inliers();
  *out = c;
  return Status::Ok();
}

void ToProto(const MergeCommand& in, proto::MergeCommand* out) {
  out->set_peer_node(in.peer_node);
  out->set_peer_address(in.peer_address);
  ToProto(in.own_map_from_peer_map, out->mutable_own_map_from_peer_map());
  for (const KeyframeCorrespondence& k : in.correspondences) {
    proto::KeyframeCorrespondence* p = out->add_correspondences();
    p->set_own(k.own.Packed());
    p->set_peer(k.peer.Packed());
    ToProto(k.own_from_peer, p->mutable_own_from_peer());
    p->set_inliers(k.inliers);
  }
  out->set_send_map(in.send_map);
}

Status FromProto(const proto::MergeCommand& in, MergeCommand* out) {
  MergeCommand m;
  DSLAM_RETURN_IF_ERROR(CheckNodeId(in.peer_node(), "merge peer"));
  if (in.peer_address().empty() || in.peer_address().size() > kMaxAddressLength ||
      in.peer_address().find(':') == std::string::npos) {
    return Status::Error("merge peer_address must be host:port");
  }
  DSLAM_RETURN_IF_ERROR(
      FromProto(in.own_map_from_peer_map(), &m.own_map_from_peer_map).WithContext("merge"));
  m.peer_node = in.peer_node();
  m.peer_address = in.peer_address();
  m.send_map = in.send_map();
  m.correspondences.resize(in.correspondences_size());
  for (int i = 0; i < in.correspondences_size(); ++i) {
    const proto::KeyframeCorrespondence& p = in.correspondences(i);
    KeyframeCorrespondence& k = m.correspondences[i];
    const std::string where = "merge correspondence " + std::to_string(i);
    DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(p.own(), &k.own).WithContext(where));
    DSLAM_RETURN_IF_ERROR(KeyframeIdFromProto(p.peer(), &k.peer).WithContext(where));
    DSLAM_RETURN_IF_ERROR(FromProto(p.own_from_peer(), &k.own_from_peer).WithContext(where));
    if (p.inliers() < 0) return Status::Error(where + ": inliers < 0");
    k.inliers = p.inliers();
  }
  *out = std::move(m);
  return Status::Ok();
}

Status ToProto(const MapTransfer& in, const DepthCodecOptions& options, proto::MapTransfer* out) {
  out->set_node(in.node);
  for (const Keyframe& kf : in.keyframes)
    DSLAM_RETURN_IF_ERROR(ToProto(kf, options, out->add_keyframes()));
  ToProto(in.pose_graph, out->mutable_pose_graph());
  for (const VirtualObject& o : in.objects) ToProto(o, out->add_objects());
  return Status::Ok();
}

Status FromProto(const proto::MapTransfer& in, MapTransfer* out) {
  MapTransfer m;
  DSLAM_RETURN_IF_ERROR(CheckNodeId(in.node(), "map transfer"));
  m.node = in.node();
  m.keyframes.resize(in.keyframes_size());
  for (int i = 0; i < in.keyframes_size(); ++i)
    DSLAM_RETURN_IF_ERROR(FromProto(in.keyframes(i), &m.keyframes[i]).WithContext("map transfer"));
  DSLAM_RETURN_IF_ERROR(FromProto(in.pose_graph(), &m.pose_graph).WithContext("map transfer"));
  m.objects.resize(in.objects_size());
  for (int i = 0; i < in.objects_size(); ++i)
    DSLAM_RETURN_IF_ERROR(FromProto(in.objects(i), &m.objects[i]).WithContext("map transfer"));
  *out = std::move(m);
  return Status::Ok();
}

}  // namespace dslam::common
