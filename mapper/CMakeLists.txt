# mapper: survey ingestion, the joint least-squares map solve, derived layers,
# export and heatmap rendering. Issues #8 and #9 fill it.
magmap_add_library(mapper PUBLIC_LIBS magmap::calib)
