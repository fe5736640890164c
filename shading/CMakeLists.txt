# Shading: BSDFs, ISHair, samplers, the integrator and Embree occlusion. Uses lights/, never the reverse.
tress_folder_library(tress_shading ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tress_shading PUBLIC tress_util tress_lights embree)
