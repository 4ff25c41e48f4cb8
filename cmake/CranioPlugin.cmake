# cranio_add_plugin(<target> SOURCES <files>... [OUTPUT_DIRECTORY <dir>])
#
# Builds a Cranio plugin: a MODULE library with no "lib" prefix, hidden symbols except the
# entry point (marked CRANIO_PLUGIN_EXPORT), linked against cranio::api. Used in this tree and
# installed with the CMake package for plugin authors (find_package(Cranio)).
function(cranio_add_plugin target)
  cmake_parse_arguments(ARG "" "OUTPUT_DIRECTORY" "SOURCES" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "cranio_add_plugin(${target}): SOURCES is required")
  endif()
  add_library(${target} MODULE ${ARG_SOURCES})
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(ARG_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIRECTORY})
  endif()
  if(TARGET cranio::api)
    target_link_libraries(${target} PRIVATE cranio::api)
  endif()
  # A plugin must resolve everything at dlopen time (the host uses RTLD_NOW).
  target_link_options(${target} PRIVATE -Wl,--no-undefined)
endfunction()
