# The commands, as objects shared by delaylab and delaylab-mpi (which differ
# only in their main: delaylab-mpi runs a grid's chunks over MPI ranks).
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/allocator.cpp)
add_library(delaylab_cli OBJECT ${cli_sources})
delaylab_cold_sources(${cli_sources} main.cpp mpi/mpi_main.cpp)  # the commands: glue around core
# TBB: run writes its tables and its pictures at once (parallel.hpp)
target_link_libraries(delaylab_cli PUBLIC delaylab::core CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
target_include_directories(delaylab_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The report library is loaded when a command first needs it (report_library.hpp),
# so the CLI compiles against its header but does not link it; the
# executables depend on it instead (an object library's dependency orders only
# its compiles under Ninja, so building only the delaylab target would not build it).
target_include_directories(delaylab_cli PRIVATE ${PROJECT_SOURCE_DIR}/reports/assembly)
target_compile_definitions(delaylab_cli PRIVATE
  DELAYLAB_BIN_TO_LIB="${DELAYLAB_BIN_TO_LIB}"
  DELAYLAB_REPORT_LIBRARY="$<TARGET_SONAME_FILE_NAME:delaylab_report>")
delaylab_warnings(delaylab_cli)
delaylab_use_pch(delaylab_cli host)

add_executable(delaylab main.cpp)
target_link_libraries(delaylab PRIVATE delaylab_cli ${CMAKE_DL_LIBS})
# jemalloc for the command, configured in allocator.cpp (why: there, and in
# docs/architecture.md, "Memory"). Not for the sanitizer builds, whose
# runtimes bring their own allocator, nor for delaylab-mpi, where Open MPI
# hooks the allocator of its own.
if(DELAYLAB_JEMALLOC AND NOT (DELAYLAB_SANITIZE OR DELAYLAB_SANITIZE_THREAD OR DELAYLAB_FUZZ))
  find_library(DELAYLAB_JEMALLOC_LIBRARY NAMES jemalloc)
  if(NOT DELAYLAB_JEMALLOC_LIBRARY)
    message(FATAL_ERROR "delaylab: jemalloc was not found: install Debian's libjemalloc-dev (scripts/deps.sh "
                        "does, as 'make' runs it), or configure with -DDELAYLAB_JEMALLOC=OFF for glibc's malloc")
  endif()
  target_sources(delaylab PRIVATE allocator.cpp)
  target_link_libraries(delaylab PRIVATE ${DELAYLAB_JEMALLOC_LIBRARY})
endif()
add_dependencies(delaylab delaylab_report)
delaylab_warnings(delaylab)
delaylab_runpath(delaylab "$ORIGIN/${DELAYLAB_BIN_TO_LIB}")
install(TARGETS delaylab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The example experiments, the paper's experiments (walgama1989/, for
# `delaylab suite`), the docs and the README they link to (../README.md),
# under <prefix>/share/delaylab: the build tree gets a copy, so that
# `delaylab examples` works in both trees.
set(DELAYLAB_DATA_SUBDIR ${CMAKE_INSTALL_DATADIR}/delaylab)
target_compile_definitions(delaylab_cli PRIVATE DELAYLAB_DATA_SUBDIR="${DELAYLAB_DATA_SUBDIR}")
set(share_dir ${PROJECT_BINARY_DIR}/${DELAYLAB_DATA_SUBDIR})
file(GLOB share_examples CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/experiments/examples/*.toml)
file(GLOB share_paper CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/experiments/walgama1989/*)
file(GLOB_RECURSE share_docs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*)
add_custom_command(OUTPUT ${share_dir}/.copied
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${share_dir}/examples ${share_dir}/walgama1989 ${share_dir}/docs
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/experiments/examples ${share_dir}/examples
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/experiments/walgama1989 ${share_dir}/walgama1989
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/docs ${share_dir}/docs
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/README.md ${share_dir}/README.md
  COMMAND ${CMAKE_COMMAND} -E touch ${share_dir}/.copied
  DEPENDS ${share_examples} ${share_paper} ${share_docs} ${PROJECT_SOURCE_DIR}/README.md
  COMMENT "Copying the examples, the paper's experiments, the docs and the README into ${DELAYLAB_DATA_SUBDIR}")
add_custom_target(delaylab_share DEPENDS ${share_dir}/.copied)
add_dependencies(delaylab delaylab_share)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/experiments/examples ${PROJECT_SOURCE_DIR}/experiments/walgama1989
  ${PROJECT_SOURCE_DIR}/docs DESTINATION ${DELAYLAB_DATA_SUBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${DELAYLAB_DATA_SUBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${DELAYLAB_DATA_SUBDIR})

# delaylab-mpi, where MPI is found (scripts/deps.sh installs OpenMPI).
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  add_executable(delaylab-mpi mpi/mpi_main.cpp)
  target_link_libraries(delaylab-mpi PRIVATE delaylab_cli MPI::MPI_CXX ${CMAKE_DL_LIBS})
  add_dependencies(delaylab-mpi delaylab_report)
  delaylab_warnings(delaylab-mpi)
  delaylab_runpath(delaylab-mpi "$ORIGIN/${DELAYLAB_BIN_TO_LIB}")
  install(TARGETS delaylab-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
