# mapper: survey ingestion, the joint least-squares map solve, derived layers,
# export and heatmap rendering. Issues #8 and #9 fill it.
magmap_add_library(mapper
  SOURCES
    src/colormap.cc
    src/heatmap.cc
    src/map_layers.cc
    src/map_solver.cc
    src/reference_trajectory.cc
    src/survey_track.cc
  PUBLIC_LIBS magmap::calib magmap::navcore
  PRIVATE_LIBS magmap_dep::opencv Ceres::ceres)
