# mapper: survey ingestion, the joint least-squares map solve, derived layers,
# export and heatmap rendering. Issues #8 and #9 fill it.
magmap_add_library(mapper
  SOURCES
    src/colormap.cc
    src/column_sources.cc
    src/field_tiles.cc
    src/heatmap.cc
    src/map_layers.cc
    src/map_solver.cc
    src/reference_trajectory.cc
    src/survey_track.cc
  PUBLIC_LIBS magmap::calib magmap::navcore
  PRIVATE_LIBS magmap_dep::opencv Ceres::ceres)
# The tiled field solve (src/field_tiles.cc) factorises with SuiteSparse's
# supernodal Cholesky when CHOLMOD is there (Ceres' SuiteSparse brings it),
# else with Eigen's simplicial LDL^T.
find_path(MAGMAP_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(MAGMAP_CHOLMOD_LIBRARY cholmod)
if(MAGMAP_CHOLMOD_INCLUDE_DIR AND MAGMAP_CHOLMOD_LIBRARY)
  target_compile_definitions(magmap_mapper PRIVATE MAGMAP_HAVE_CHOLMOD)
  target_include_directories(magmap_mapper SYSTEM PRIVATE ${MAGMAP_CHOLMOD_INCLUDE_DIR})
  target_link_libraries(magmap_mapper PRIVATE ${MAGMAP_CHOLMOD_LIBRARY})
endif()
