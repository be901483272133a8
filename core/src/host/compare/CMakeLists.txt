# compare: what `delaylab diff` reads back from two runs' outputs (the CSV
# files delaylab writes); used by the CLI and by the report library's overlays.
target_sources(delaylab_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/csv_read.cpp)
target_include_directories(delaylab_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
