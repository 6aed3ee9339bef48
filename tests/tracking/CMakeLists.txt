artiface_add_test(NAME tracking/beads SRCS beads_test.cc LINK Artiface::tracking Artiface::synth)
artiface_add_test(NAME tracking/geometry SRCS geometry_test.cc LINK Artiface::tracking Artiface::synth)
artiface_add_test(NAME tracking/tracker SRCS tracker_test.cc LINK Artiface::tracking Artiface::synth)
artiface_add_test(NAME tracking/lips SRCS lips_test.cc LINK Artiface::tracking Artiface::synth)
artiface_add_test(NAME tracking/assignment SRCS assignment_test.cc LINK Artiface::tracking)
artiface_add_test(NAME tracking/incisor_prediction SRCS incisor_prediction_test.cc
  LINK Artiface::tracking Artiface::synth Artiface::formats)
