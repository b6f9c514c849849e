# dslam-replay: a fleet of recorded keyframe streams played to an mnode (docs/backend.md,
# "Fleet scale"); the library is what the tests use.
dslam_library(dslam_replay SOURCES fleet_streams.cc fleet_plan.cc fleet_score.cc fleet_replay.cc
  DEPS dslam_mnode dslam_experiment dslam_eval dslam_io dslam_net dslam_wire dslam_core)
target_include_directories(dslam_replay PUBLIC ${PROJECT_SOURCE_DIR}/tools)
dslam_executable(dslam-replay SOURCES main.cc DEPS dslam_replay)
