// Sim(3) pose-graph optimisation on a snapshot of the map's pose graph: a pure function
// (no state, no threads), so the optimisation thread can run it while the map keeps
// growing and publish the result in one step. Ceres stays inside the .cc.
//
// Edge residual (DESIGN.md, notes/semi-dense-slam.md):
//   r_ij = sqrt(information_ij) * log_Sim3( measured_ij^-1 * pose_i^-1 * pose_j ),
// with pose = map_from_kf and measured_ij = kf_i_from_kf_j.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/map/map_types.h"

namespace dslam::enode {

struct PoseGraphOptimiserOptions {
  enum class Loss { kNone, kHuber, kCauchy };
  // Robust loss on each edge's squared whitened residual (Ceres convention: scale = the
  // residual norm where the loss starts to bend).
  Loss loss = Loss::kHuber;
  double loss_scale = 3.0;
  int max_iterations = 100;
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  int num_threads = 1;
  // Vertices held fixed (gauge). Empty: the first vertex of the graph is fixed.
  std::vector<common::KeyframeId> fixed;
  // Edges naming a vertex missing from the snapshot: skipped (counted) or an error.
  bool skip_dangling_edges = true;

  common::Status Check() const;
};

struct PoseGraphOptimisationSummary {
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double time_s = 0.0;
  bool converged = false;  // Ceres reported convergence (not hitting max_iterations)
  int edges_used = 0;
  int edges_skipped = 0;
  int fixed_vertices = 0;
  std::string report;  // Ceres brief report
};

struct PoseGraphOptimisationResult {
  // The snapshot's vertices, in the same order, with optimised map_from_kf.
  std::vector<common::PoseGraphVertex> vertices;
  PoseGraphOptimisationSummary summary;
};

// Errors: invalid options, duplicate vertex ids, non-finite poses/measurements, an
// information matrix that is not symmetric positive definite, a fixed id not in the graph,
// or a solver failure.
common::Result<PoseGraphOptimisationResult> OptimisePoseGraph(
    const common::PoseGraph& graph, const PoseGraphOptimiserOptions& options);

}  // namespace dslam::enode
