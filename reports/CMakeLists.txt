# delaylab::reports — off-screen plotting on OpenCV (figures of stacked line
# plots, heat maps) and PNG output. It does not depend on delaylab::core, so it
# can be reused by anything that has numbers to draw.
file(GLOB report_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(delaylab_reports SHARED ${report_sources})
add_library(delaylab::reports ALIAS delaylab_reports)
target_include_directories(delaylab_reports PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# OpenCV's headers trip C++20 deprecation warnings; include them as system headers.
target_include_directories(delaylab_reports SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# The public headers use cv::Mat, cv::Rect and cv::Point2d (opencv_core);
# imgproc is public too, as users of a rendered cv::Mat (and our tests)
# convert images. FreeType and HarfBuzz (the text) and zlib (the PNGs, src/png.cpp) stay private:
# OpenCV's image-codec module would bring GDAL, poppler, HDF5 and a hundred
# more libraries into every process that draws.
target_link_libraries(delaylab_reports
  PUBLIC opencv_core opencv_imgproc
  PRIVATE Freetype::Freetype PkgConfig::HarfBuzz ZLIB::ZLIB TBB::tbb)
# the PNG bands are compressed in parallel by core's one fork-join helper (header-only)
target_include_directories(delaylab_reports PRIVATE ${PROJECT_SOURCE_DIR}/core/src/host/support)
set_target_properties(delaylab_reports PROPERTIES
  OUTPUT_NAME delaylab_reports EXPORT_NAME reports
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
delaylab_warnings(delaylab_reports)
delaylab_runpath(delaylab_reports)

install(TARGETS delaylab_reports LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/delaylab DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# delaylab::report — assembles a finished grid into plots and index.html. It
# links the host (core) and the plotting layer above.
file(GLOB assembly_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/assembly/*.cpp)
add_library(delaylab_report SHARED ${assembly_sources})
delaylab_cold_sources(${assembly_sources})  # once per run: the plots' data and index.html
add_library(delaylab::report ALIAS delaylab_report)
# TBB: the plots of a run are drawn in parallel (write_plots.cpp, parallel.hpp)
target_link_libraries(delaylab_report PUBLIC delaylab_reports delaylab_core PRIVATE TBB::tbb)
target_include_directories(delaylab_report PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/assembly>)
set_target_properties(delaylab_report PROPERTIES
  OUTPUT_NAME delaylab_report VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
delaylab_warnings(delaylab_report)
delaylab_use_pch(delaylab_report host)
delaylab_runpath(delaylab_report "$ORIGIN")
install(TARGETS delaylab_report LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
