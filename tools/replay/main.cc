// dslam-replay: plays keyframe streams recorded from real enode runs (an mnode's
// --state-dir) to an mnode as N agents, each its own node connection with its own start
// transform, measures the mnode and scores its merges (docs/backend.md, "Fleet scale").
#include <iostream>

#include "common/core/flags.h"
#include "common/core/logging.h"
#include "replay/fleet_replay.h"

int main(int argc, char** argv) {
  using dslam::common::FlagParser;
  std::string streams_dir, manifest;
  int agents = 2, first_node = 101, seed = 1, max_keyframes = 0;
  double max_translation = 5.0, min_scale = 0.5, max_scale = 2.0;
  bool plan_only = false;
  dslam::tools::ReplayOptions o;
  FlagParser flags(
      "dslam-replay",
      "Replays keyframe streams recorded by a real mnode (--state-dir of a run with real enodes)\n"
      "to an mnode as N agents: agent i plays stream i mod K as node FIRST+i over its own TCP\n"
      "link (the enode's protocol), from its own start point, under its own random Sim(3) start\n"
      "transform (fixed seed), at the recorded pace x --speed or at --rate keyframes/s, with a\n"
      "pose graph every --pose-graph-every keyframes. Samples the mnode's CPU/RSS (--mnode-pid)\n"
      "and --status-file, waits until it decided every keyframe, scores its merges from\n"
      "events.jsonl against the applied transforms and the streams' ground truth, and writes\n"
      "OUT/fleet.json, timeline.csv, agents.csv and merges.csv. Exit 0 ok, 1 error, 2 bad flags.");
  flags.Add("streams", &streams_dir, "recorded streams: a recording mnode's --state-dir");
  flags.Add("manifest", &manifest,
            "lines 'NODE PLACE GROUNDTRUTH' naming each recorded stream's place and ground truth "
            "(default: STREAMS/streams.txt if present, else each node its own place, unscored)");
  flags.Add("mnode", &o.mnode, "the mnode to replay to, HOST:PORT");
  flags.Add("agents", &agents, "number of agents (separate node connections)");
  flags.Add("first-node-id", &first_node, "node id of the first agent (then consecutive)");
  flags.Add("seed", &seed, "seed of the start transforms and send phases");
  flags.Add("speed", &o.speed, "replay at the recorded pace times this");
  flags.Add("rate", &o.rate_kf_s,
            "keyframes per second per agent instead of the recorded pace (0 = recorded)");
  flags.Add("max-keyframes", &max_keyframes,
            "keyframes per agent (0 = its stream once; more wraps around the stream)");
  flags.Add("pose-graph-every", &o.pose_graph_every, "keyframes between an agent's pose graphs");
  flags.Add("max-translation", &max_translation,
            "start transforms: translation within +-this, metres");
  flags.Add("min-scale", &min_scale, "start transforms: smallest scale");
  flags.Add("max-scale", &max_scale, "start transforms: largest scale");
  flags.Add("mnode-status", &o.status_file,
            "the mnode's --status-file (latency, shed queries, queue)");
  flags.Add("mnode-pid", &o.mnode_pid, "the mnode's process id, for CPU and RSS (0 = not sampled)");
  flags.Add("mnode-events", &o.events_file,
            "the mnode's events.jsonl, for scoring merges ('' = unscored)");
  flags.Add("key-file", &o.key_file, "shared key of the mnode");
  flags.Add("out", &o.out_dir, "output folder");
  flags.Add("drain-timeout", &o.drain_timeout_s,
            "seconds after the last keyframe for the mnode to decide every keyframe");
  flags.Add("max-rotation-deg", &o.score.max_rotation_deg, "a merge off by more is wrong");
  flags.Add("max-translation-err", &o.score.max_translation_m,
            "a merge off by more (metres) is wrong");
  flags.AddSwitch("plan-only", &plan_only,
                  "print the agents' plan (stream, start, transform) and exit");
  const dslam::common::Status parsed = flags.Parse(argc, argv);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  if (!parsed.ok()) {
    std::cerr << "dslam-replay: " << parsed.message() << "\n\n" << flags.Help();
    return 2;
  }
  if (streams_dir.empty()) {
    std::cerr << "dslam-replay: --streams DIR is required\n";
    return 2;
  }
  dslam::common::InitLogging(argv[0]);
  auto streams = dslam::tools::LoadStreams(streams_dir, manifest);
  if (!streams.ok()) {
    std::cerr << "dslam-replay: " << streams.message() << "\n";
    return 1;
  }
  dslam::tools::FleetPlanOptions plan;
  plan.agents = agents;
  plan.first_node = static_cast<uint32_t>(std::max(0, first_node));
  plan.seed = static_cast<uint64_t>(seed);
  plan.max_translation_m = max_translation;
  plan.min_scale = min_scale;
  plan.max_scale = max_scale;
  plan.max_keyframes = max_keyframes;
  o.seed = plan.seed;
  auto plans = dslam::tools::PlanFleet(plan, *streams);
  if (!plans.ok()) {
    std::cerr << "dslam-replay: " << plans.message() << "\n";
    return 2;
  }
  if (plan_only) {
    for (const auto& a : *plans) {
      const auto& s = (*streams)[a.stream];
      std::cout << "agent " << a.node << ": stream of node " << s.node << " (" << s.place << ", "
                << s.keyframes.size() << " keyframes) from keyframe " << a.start << ", "
                << a.keyframes
                << " keyframes, map_from_recorded t=" << a.map_from_recorded.translation.transpose()
                << " s=" << a.map_from_recorded.scale << "\n";
    }
    return 0;
  }
  if (const auto check = o.Check(); !check.ok()) {
    std::cerr << "dslam-replay: " << check.message() << "\n";
    return 2;
  }
  auto result = dslam::tools::RunReplay(o, *streams, *plans);
  if (!result.ok()) {
    DSLAM_LOG(ERROR, "replay") << result.message();
    return 1;
  }
  return 0;
}
