# delaylab::plugin_api — what a plugin links: parameters, model and state-space
# builders, Kalman filtering, the random stream. Shared, so plugins, analysis
# and the engine share one definition of each.
file(GLOB api_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/api/*.cpp)
add_library(delaylab_plugin_api SHARED ${api_sources})
add_library(delaylab::plugin_api ALIAS delaylab_plugin_api)
target_include_directories(delaylab_plugin_api PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(delaylab_plugin_api PUBLIC Eigen3::Eigen Boost::headers)
target_compile_features(delaylab_plugin_api PUBLIC cxx_std_20)  # plugins need it too (std::span)
set_target_properties(delaylab_plugin_api PROPERTIES
  OUTPUT_NAME delaylab_plugin_api EXPORT_NAME plugin_api
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
delaylab_warnings(delaylab_plugin_api)
delaylab_use_pch(delaylab_plugin_api api)
delaylab_runpath(delaylab_plugin_api)

# delaylab::core — the host: plugin loader, experiment files, engine loop,
# grid runner, metrics. Its headers (core/src/host) are for in-tree users only.
file(GLOB host_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/host/*.cpp)
add_library(delaylab_core SHARED ${host_sources})
delaylab_cold_sources(
  src/host/atomic_file.cpp src/host/chunks.cpp src/host/elf_symbols.cpp src/host/expect.cpp src/host/human.cpp
  src/host/labels.cpp src/host/loader.cpp src/host/output_generation.cpp src/host/plots.cpp src/host/result_store.cpp)
add_library(delaylab::core ALIAS delaylab_core)
target_include_directories(delaylab_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src/host>)
target_link_libraries(delaylab_core
  PUBLIC delaylab_plugin_api nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus TBB::tbb SQLite::SQLite3 ${CMAKE_DL_LIBS})
target_compile_definitions(delaylab_core PRIVATE
  BOOST_DLL_USE_STD_FS
  DELAYLAB_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_PREFIX}/${DELAYLAB_PLUGIN_SUBDIR}"
  DELAYLAB_PLUGIN_SUBDIR="${DELAYLAB_PLUGIN_SUBDIR}")
set_target_properties(delaylab_core PROPERTIES
  OUTPUT_NAME delaylab_core VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
delaylab_warnings(delaylab_core)
delaylab_use_pch(delaylab_core host)
delaylab_runpath(delaylab_core "$ORIGIN")
add_subdirectory(src/host/compare)  # delaylab diff's readers (issue 28)

add_subdirectory(cli)

install(TARGETS delaylab_plugin_api EXPORT delaylabTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS delaylab_core LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/delaylab DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The structured Kalman kernels' long loops (large d) ran up to 20% slower
# or faster with where the linker happened to put them (bench_kalman, same
# instructions); aligned loops make the speed not depend on that.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/api/kalman_filter.cpp PROPERTIES COMPILE_OPTIONS "-falign-loops=32")
endif()
