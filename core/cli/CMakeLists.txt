# The commands, as objects shared by delaylab and delaylab-mpi (which differ
# only in their main: delaylab-mpi runs a grid's chunks over MPI ranks).
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(delaylab_cli OBJECT ${cli_sources})
target_link_libraries(delaylab_cli PUBLIC delaylab::core CLI11::CLI11 nlohmann_json::nlohmann_json)
target_include_directories(delaylab_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The report library is loaded when a command first needs it (report_library.hpp),
# so the CLI compiles against its header but does not link it.
target_include_directories(delaylab_cli PRIVATE ${PROJECT_SOURCE_DIR}/reports/assembly)
add_dependencies(delaylab_cli delaylab_report)
target_compile_definitions(delaylab_cli PRIVATE
  DELAYLAB_BIN_TO_LIB="${DELAYLAB_BIN_TO_LIB}"
  DELAYLAB_REPORT_LIBRARY="$<TARGET_SONAME_FILE_NAME:delaylab_report>")
delaylab_warnings(delaylab_cli)

add_executable(delaylab main.cpp)
target_link_libraries(delaylab PRIVATE delaylab_cli ${CMAKE_DL_LIBS})
delaylab_warnings(delaylab)
delaylab_runpath(delaylab "$ORIGIN/${DELAYLAB_BIN_TO_LIB}")
install(TARGETS delaylab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# delaylab-mpi, where MPI is found (scripts/deps.sh installs OpenMPI).
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  add_executable(delaylab-mpi mpi/mpi_main.cpp)
  target_link_libraries(delaylab-mpi PRIVATE delaylab_cli MPI::MPI_CXX ${CMAKE_DL_LIBS})
  delaylab_warnings(delaylab-mpi)
  delaylab_runpath(delaylab-mpi "$ORIGIN/${DELAYLAB_BIN_TO_LIB}")
  install(TARGETS delaylab-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
