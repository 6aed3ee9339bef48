artiface_add_test(NAME synth/image_effects SRCS image_effects_test.cc LINK Artiface::synth)
