dslam_test(frame_decoder_test LABEL unit SOURCES frame_decoder_test.cc DEPS dslam_net)
dslam_test(send_queue_test LABEL unit SOURCES send_queue_test.cc DEPS dslam_net)
dslam_test(net_auth_test LABEL unit LABELS security SOURCES auth_test.cc DEPS dslam_net)
dslam_test(net_stream_test LABEL unit LABELS security SOURCES stream_test.cc DEPS dslam_net)
