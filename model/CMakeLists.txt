# The modelling core: Eigen and the standard library only (docs/architecture.md).
artiface_add_library(NAME model
  SRCS observations.cc recipe.cc pca.cc linear_model.cc validation.cc transform.cc
       group_predictor.cc nomogram.cc planted.cc
  PUBLIC_LINK Artiface::util Eigen3::Eigen)
