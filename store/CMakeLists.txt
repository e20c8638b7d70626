# store: the SQLite site database. Issue #7 fills it.
magmap_add_library(store PUBLIC_LIBS magmap::navcore)
