artiface_add_library(NAME util SRCS error.cc atomic_file.cc)
