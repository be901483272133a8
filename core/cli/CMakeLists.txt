file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(delaylab ${cli_sources})
target_link_libraries(delaylab PRIVATE delaylab::core CLI11::CLI11 nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# The report library is loaded when a command first needs it (report_library.hpp),
# so the CLI compiles against its header but does not link it.
target_include_directories(delaylab PRIVATE ${PROJECT_SOURCE_DIR}/reports/assembly)
add_dependencies(delaylab delaylab_report)
target_compile_definitions(delaylab PRIVATE
  DELAYLAB_BIN_TO_LIB="${DELAYLAB_BIN_TO_LIB}"
  DELAYLAB_REPORT_LIBRARY="$<TARGET_SONAME_FILE_NAME:delaylab_report>")
delaylab_warnings(delaylab)
delaylab_runpath(delaylab "$ORIGIN/${DELAYLAB_BIN_TO_LIB}")
install(TARGETS delaylab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
