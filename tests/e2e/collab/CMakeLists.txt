dslam_test(collab_e2e_test LABEL e2e SOURCES collab_e2e_test.cc DEPS dslam_experiment dslam_eval
  TIMEOUT 900)
# The same collaborative run with ORB features (enode --descriptor orb; docs/descriptors.md).
dslam_test(orb_e2e_test LABEL e2e SOURCES orb_e2e_test.cc DEPS dslam_experiment dslam_wire
  TIMEOUT 300)
dslam_test(three_node_e2e_test LABEL e2e SOURCES three_node_e2e_test.cc DEPS dslam_experiment dslam_eval
  TIMEOUT 1200)
dslam_test(loop_closure_e2e_test LABEL e2e SOURCES loop_closure_e2e_test.cc DEPS dslam_experiment dslam_eval
  TIMEOUT 900)
dslam_test(submap_e2e_test LABEL e2e LABELS fault SOURCES submap_e2e_test.cc DEPS dslam_experiment dslam_eval
  dslam_render TIMEOUT 900)
dslam_test(fault_e2e_test LABEL e2e LABELS fault SOURCES fault_e2e_test.cc DEPS dslam_experiment dslam_eval
  dslam_render dslam_fault_proxy dslam_wire TIMEOUT 900)
# Experiment III's tool on a short rendered pair (dslam-experiment real).
dslam_test(real_experiment_e2e_test LABEL e2e SOURCES real_e2e_test.cc DEPS dslam_experiment
  TIMEOUT 600)
