# navcore: base types, time, frames, geodesy, the geomagnetic model, sensor
# logs and their readers, and (as they land) the navigation filter. Depends on
# no database, solver or image library.
magmap_add_library(navcore
  SOURCES
    src/accuracy.cc
    src/attitude.cc
    src/compass_gate.cc
    src/data_paths.cc
    src/errors.cc
    src/field_fit.cc
    src/geodesy.cc
    src/geomag.cc
    src/log_io.cc
    src/log_validation.cc
    src/map_field_reference.cc
    src/map_matcher.cc
    src/motion_direction.cc
    src/navigator.cc
    src/pdr_ekf.cc
    src/reader_columns.cc
    src/reader_gpx.cc
    src/reader_ilc2020.cc
    src/reader_ipin.cc
    src/reader_magmap_csv.cc
    src/reader_nmea.cc
    src/sensor_log.cc
    src/step_detector.cc
    src/step_interpolation.cc
    src/step_length.cc
    src/site_map.cc
    src/time.cc
    src/trajectory_io.cc
  PUBLIC_LIBS Eigen3::Eigen
  PRIVATE_LIBS magmap_dep::GeographicLib yaml-cpp EXPAT::EXPAT ${CMAKE_DL_LIBS})
target_compile_definitions(magmap_navcore PRIVATE
  MAGMAP_SOURCE_DATA_DIR="${MAGMAP_SOURCE_DATA_DIR}"
  MAGMAP_INSTALL_DATA_DIR="${MAGMAP_INSTALL_DATA_DIR}"
  MAGMAP_SHARED_DATA_DIR="${MAGMAP_SHARED_DATA_DIR}")
