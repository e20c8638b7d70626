# Shared compile settings and the one-line library/test helpers.

add_library(magmap_warnings INTERFACE)
target_compile_options(magmap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                       $<$<BOOL:${MAGMAP_WERROR}>:-Werror>)
# The sanitizer build: AddressSanitizer and the UndefinedBehaviorSanitizer's
# arithmetic, conversion, bounds and return checks. Its null, alignment,
# object-size, pointer-overflow and vptr checks instrument every member
# access and halve the build's speed (g++ 12 -O1: 49 -> 24 s for
# mag_calibration.cc, 31 -> 21 s for pdr_ekf.cc). What is given up: a
# misaligned access, a member call through a null `this` that reads
# nothing, a bad downcast. AddressSanitizer still reports a null or wild
# dereference and every access out of bounds.
if(MAGMAP_SANITIZE)
  target_compile_options(magmap_warnings INTERFACE -fsanitize=address,undefined
                         -fno-sanitize=null,alignment,object-size,pointer-overflow,vptr
                         -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(magmap_warnings INTERFACE -fsanitize=address,undefined)
endif()

# magmap_add_library(<folder> SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Builds magmap_<folder> (alias magmap::<folder>) as a shared library with its
# public headers under <folder>/include, and installs both.
function(magmap_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  set(target magmap_${name})
  if(NOT ARG_SOURCES)
    # A folder whose capability has not landed yet: headers and dependencies only.
    add_library(${target} INTERFACE)
    add_library(magmap::${name} ALIAS ${target})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_LIBS})
  else()
    add_library(${target} SHARED ${ARG_SOURCES})
    add_library(magmap::${name} ALIAS ${target})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${name}
                          VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS}
                          $<BUILD_INTERFACE:magmap_warnings>)
  endif()
  install(TARGETS ${target} EXPORT magmapTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
