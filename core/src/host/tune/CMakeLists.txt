# `delaylab tune` (docs/tuning.md): the [tune] section, the search over a
# cell's knobs (NLopt's COBYLA from the best points of a coarse exact grid)
# and its results. Part of delaylab_core; its header is visible to the CLI.
target_sources(delaylab_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tune.cpp)
target_include_directories(delaylab_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(delaylab_core PRIVATE NLopt::nlopt)
