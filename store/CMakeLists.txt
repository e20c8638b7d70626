# store: the SQLite site database (schema, migrations, sites, floors,
# devices, surveys, versioned maps). SQLite and JSON stay private: the public
# headers need only navcore.
magmap_add_library(store
  SOURCES
    src/blob_codec.cc
    src/map_store.cc
    src/schema.cc
    src/site_database.cc
    src/sqlite_util.cc
    src/survey_store.cc
  PUBLIC_LIBS magmap::navcore
  PRIVATE_LIBS SQLite::SQLite3 fmt::fmt nlohmann_json::nlohmann_json)
