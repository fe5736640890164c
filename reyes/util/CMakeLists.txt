# The floor: maths, sampling warps, random numbers, diagnostics, logging, statistics.
tress_folder_library(tress_util ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(tress_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tress_util PUBLIC tress_options glm::glm fmt::fmt TBB::tbb Threads::Threads)
