# Lights: environment and area lights with their samplers. Stands on reyes/util only.
tress_folder_library(tress_lights ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tress_lights PUBLIC tress_util OpenImageIO::OpenImageIO)
