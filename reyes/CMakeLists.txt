# The pipeline: RIB input, scene, primitives, dicing, buckets, hider, film, output, commands.
tress_folder_library(tress_rib ${CMAKE_CURRENT_SOURCE_DIR}/rib)
target_link_libraries(tress_rib PUBLIC tress_util ZLIB::ZLIB)

tress_folder_library(tress_reyes ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tress_reyes PUBLIC tress_rib tress_shading tress_lights tress_util
  tress_opensubdiv OpenImageIO::OpenImageIO PkgConfig::OCIO CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(tress_reyes PRIVATE
  TRESS_DEFAULT_OCIO_CONFIG="${PROJECT_SOURCE_DIR}/docs/ocio/config.ocio")

add_executable(tress main.cpp)
target_link_libraries(tress PRIVATE tress_reyes)
