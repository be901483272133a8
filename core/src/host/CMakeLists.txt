# The host's rooms (docs/architecture.md, "Where each part lives"): one object
# library each, whose headers only the rooms that declare it with USES can
# include. A room's include folder reaches a file only through these
# declarations, so an #include across a boundary the table below does not
# allow fails to compile ("No such file"); the layering test
# (tests/integration/layering_check.sh) refuses the other ways round it (an
# include with a folder in its name). From the bottom up:
#
#   support      files, CSV, JSON numbers, UTF-8, numbers as text, fork-join
#   loading      finding, checking and loading plugin libraries
#   experiment   reading an experiment file: sections, --set, seconds, plots, metrics
#   loop         running one loop: the engine and its run's metrics
#   analysis     the exact analysis of one experiment's loop
#   grid         a grid's cells and running many: runner, chunks, result store,
#                the exact analysis over the cells
#   claims       [[expect]] claims checked on a grid's results
#   output       the output folder and what goes into it
#   tune         `delaylab tune`: knobs searched under constraints (NLopt)
#
# delaylab_room(NAME [USES room…] [PRIVATE dependency…])
function(delaylab_room name)
  cmake_parse_arguments(ROOM "" "" "USES;PRIVATE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_library(delaylab_room_${name} OBJECT ${sources})
  target_include_directories(delaylab_room_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${name}>)
  list(TRANSFORM ROOM_USES PREPEND delaylab_room_)
  target_link_libraries(delaylab_room_${name} PUBLIC delaylab_plugin_api nlohmann_json::nlohmann_json ${ROOM_USES}
    PRIVATE ${ROOM_PRIVATE})
  delaylab_warnings(delaylab_room_${name})
  delaylab_use_pch(delaylab_room_${name} host)
  set_property(GLOBAL APPEND PROPERTY DELAYLAB_ROOMS delaylab_room_${name})
endfunction()

delaylab_room(support PRIVATE TBB::tbb)
delaylab_room(loading USES support PRIVATE ${CMAKE_DL_LIBS})
delaylab_room(experiment USES loading support PRIVATE tomlplusplus::tomlplusplus)
delaylab_room(loop USES experiment support)
delaylab_room(analysis USES experiment support PRIVATE TBB::tbb)
delaylab_room(grid USES loop analysis experiment support PRIVATE TBB::tbb SQLite::SQLite3 tomlplusplus::tomlplusplus)
delaylab_room(claims USES grid analysis experiment support PRIVATE tomlplusplus::tomlplusplus)
delaylab_room(output USES grid experiment support PRIVATE TBB::tbb)
delaylab_room(tune USES claims grid analysis loop experiment support PRIVATE NLopt::nlopt TBB::tbb)

# the rooms that read what the fuzzers write: an experiment file, a plugin's
# declarations, a result store (tests/fuzz)
foreach(room experiment loading grid)
  delaylab_fuzz_compares(delaylab_room_${room})
endforeach()

target_compile_definitions(delaylab_room_loading PRIVATE
  BOOST_DLL_USE_STD_FS
  DELAYLAB_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_PREFIX}/${DELAYLAB_PLUGIN_SUBDIR}"
  DELAYLAB_PLUGIN_SUBDIR="${DELAYLAB_PLUGIN_SUBDIR}")

delaylab_cold_sources(
  support/atomic_file.cpp support/output_name.cpp grid/chunks.cpp loading/elf_symbols.cpp claims/expect.cpp support/human.cpp
  output/labels.cpp loading/loader.cpp output/output_generation.cpp experiment/plots.cpp grid/result_store.cpp)
