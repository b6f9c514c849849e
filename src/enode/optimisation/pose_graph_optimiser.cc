#include "enode/optimisation/pose_graph_optimiser.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <ceres/ceres.h>

#include "common/geometry/sim3_manifold.h"
#include "enode/optimisation/sim3_residual.h"

namespace dslam::enode {

using common::Matrix7d;
using common::Result;
using common::Status;

namespace {

// Upper-triangular S with S^T S = information, so |S r|^2 = r^T information r.
Result<Matrix7d> SqrtInformation(const Matrix7d& information) {
  if (!information.allFinite()) return Status::Error("information matrix is not finite");
  if (!information.isApprox(information.transpose(), 1e-9))
    return Status::Error("information matrix is not symmetric");
  const Eigen::LLT<Matrix7d> llt(information);
  if (llt.info() != Eigen::Success)
    return Status::Error("information matrix is not positive definite");
  return Matrix7d(llt.matrixU());
}

ceres::LossFunction* MakeLoss(const PoseGraphOptimiserOptions& o) {
  switch (o.loss) {
    case PoseGraphOptimiserOptions::Loss::kHuber:
      return new ceres::HuberLoss(o.loss_scale);
    case PoseGraphOptimiserOptions::Loss::kCauchy:
      return new ceres::CauchyLoss(o.loss_scale);
    case PoseGraphOptimiserOptions::Loss::kNone:
      break;
  }
  return nullptr;
}

}  // namespace

Status PoseGraphOptimiserOptions::Check() const {
  if (loss != Loss::kNone && !(loss_scale > 0.0))
    return Status::Error("pose graph: loss_scale must be positive");
  if (max_iterations < 1) return Status::Error("pose graph: max_iterations must be >= 1");
  if (!(function_tolerance >= 0.0 && gradient_tolerance >= 0.0 && parameter_tolerance >= 0.0))
    return Status::Error("pose graph: tolerances must be >= 0");
  if (num_threads < 1) return Status::Error("pose graph: num_threads must be >= 1");
  return Status::Ok();
}

Result<PoseGraphOptimisationResult> OptimisePoseGraph(const common::PoseGraph& graph,
                                                      const PoseGraphOptimiserOptions& options) {
  DSLAM_RETURN_IF_ERROR(options.Check());
  PoseGraphOptimisationResult out;
  out.vertices = graph.vertices;
  if (graph.vertices.empty()) return out;

  std::unordered_map<common::KeyframeId, size_t> index;
  std::vector<common::Sim3Params> params(graph.vertices.size());
  for (size_t i = 0; i < graph.vertices.size(); ++i) {
    const common::PoseGraphVertex& v = graph.vertices[i];
    if (!v.map_from_kf.IsFinite())
      return Status::Error("pose graph: vertex " + v.id.ToString() + " has a non-finite pose");
    if (!index.emplace(v.id, i).second)
      return Status::Error("pose graph: duplicate vertex " + v.id.ToString());
    params[i] = common::ToParams(v.map_from_kf);
  }

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (auto& p : params) problem.AddParameterBlock(p.data(), 8, common::NewSim3Manifold());

  for (const common::PoseGraphEdge& e : graph.edges) {
    const auto it_i = index.find(e.from);
    const auto it_j = index.find(e.to);
    if (it_i == index.end() || it_j == index.end()) {
      if (!options.skip_dangling_edges)
        return Status::Error("pose graph: edge " + e.from.ToString() + " -> " + e.to.ToString() +
                             " names a missing vertex");
      ++out.summary.edges_skipped;
      continue;
    }
    if (it_i->second == it_j->second || !e.from_from_to.IsFinite())
      return Status::Error("pose graph: edge " + e.from.ToString() + " -> " + e.to.ToString() +
                           " is a self-loop or not finite");
    Result<Matrix7d> sqrt_info = SqrtInformation(e.information);
    if (!sqrt_info.ok())
      return sqrt_info.status().WithContext("pose graph: edge " + e.from.ToString() + " -> " +
                                            e.to.ToString());
    auto* cost = new ceres::AutoDiffCostFunction<internal::Sim3EdgeCost, 7, 8, 8>(
        new internal::Sim3EdgeCost(e.from_from_to, *sqrt_info));
    problem.AddResidualBlock(cost, MakeLoss(options), params[it_i->second].data(),
                             params[it_j->second].data());
    ++out.summary.edges_used;
  }

  if (options.fixed.empty()) {
    problem.SetParameterBlockConstant(params[0].data());
    out.summary.fixed_vertices = 1;
  }
  for (const common::KeyframeId& id : options.fixed) {
    const auto it = index.find(id);
    if (it == index.end())
      return Status::Error("pose graph: fixed vertex " + id.ToString() + " is not in the graph");
    problem.SetParameterBlockConstant(params[it->second].data());
    ++out.summary.fixed_vertices;
  }

  if (out.summary.edges_used == 0) {
    out.summary.converged = true;
    return out;
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (!summary.IsSolutionUsable())
    return Status::Error("pose graph: solver failed: " + summary.message);

  for (size_t i = 0; i < out.vertices.size(); ++i)
    out.vertices[i].map_from_kf = common::FromParams(params[i].data());
  out.summary.iterations = static_cast<int>(summary.iterations.size());
  out.summary.initial_cost = summary.initial_cost;
  out.summary.final_cost = summary.final_cost;
  out.summary.time_s = summary.total_time_in_seconds;
  out.summary.converged = summary.termination_type == ceres::CONVERGENCE;
  out.summary.report = summary.BriefReport();
  return out;
}

}  // namespace dslam::enode
