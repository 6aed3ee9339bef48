artiface_add_test(NAME synth/image_effects SRCS image_effects_test.cc LINK Artiface::synth)
artiface_add_test(NAME synth/articulation SRCS articulation_test.cc LINK Artiface::synth)
artiface_add_test(NAME synth/scene SRCS scene_test.cc LINK Artiface::synth)
artiface_add_test(NAME synth/live_source SRCS live_source_test.cc LINK Artiface::synth Artiface::capture)
