# Third-party dependencies, all from Debian 12 packages (scripts/setup installs
# them). Libraries the public headers do not need are linked PRIVATE by the
# folders that use them; the shared libraries keep them out of consumers.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GeographicLib REQUIRED)        # /usr/share/cmake/geographiclib
find_package(Ceres 2.1 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(EXPAT REQUIRED)                 # GPX reader (navcore, private)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)

if(NOT TARGET magmap_dep::GeographicLib)
  add_library(magmap_dep::GeographicLib INTERFACE IMPORTED)
  target_include_directories(magmap_dep::GeographicLib INTERFACE ${GeographicLib_INCLUDE_DIRS})
  target_link_libraries(magmap_dep::GeographicLib INTERFACE ${GeographicLib_LIBRARIES})
endif()

# OpenCV: only core, imgproc and imgcodecs are needed (rendering). Debian's
# per-module -dev packages ship no OpenCVConfig.cmake (that comes with the
# much larger libopencv-dev), so locate the three modules directly.
find_path(MAGMAP_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
set(_magmap_cv_libs)
foreach(_m core imgproc imgcodecs)
  find_library(MAGMAP_OPENCV_${_m} opencv_${_m} REQUIRED)
  list(APPEND _magmap_cv_libs ${MAGMAP_OPENCV_${_m}})
endforeach()
if(NOT TARGET magmap_dep::opencv)
  add_library(magmap_dep::opencv INTERFACE IMPORTED)
  target_include_directories(magmap_dep::opencv SYSTEM INTERFACE ${MAGMAP_OPENCV_INCLUDE_DIR})
  target_link_libraries(magmap_dep::opencv INTERFACE ${_magmap_cv_libs})
endif()
