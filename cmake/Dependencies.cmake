# Every dependency comes from Debian 12's packages (see docs/dependencies.md for the traps).
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# Trap 2: OpenImageIO's exported target names OpenCV's include directory, which exists only when
# libopencv-dev is installed. Drop that entry from both include lists.
find_package(OpenImageIO REQUIRED)
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(FILTER dirs EXCLUDE REGEX "opencv")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()

# Trap 3: OpenColorIO's CMake config computes a wrong prefix; use pkg-config instead.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OCIO REQUIRED IMPORTED_TARGET OpenColorIO)

# Trap 1: OpenSubdiv's CMake config names static libraries Debian does not ship.
find_path(OSD_INCLUDE_DIR opensubdiv/version.h REQUIRED)
find_library(OSD_CPU_LIBRARY NAMES osdCPU REQUIRED)
add_library(tress_opensubdiv INTERFACE)
target_include_directories(tress_opensubdiv SYSTEM INTERFACE ${OSD_INCLUDE_DIR})
target_link_libraries(tress_opensubdiv INTERFACE ${OSD_CPU_LIBRARY})

if(TRESS_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(TRESS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# A static library of every .cpp in a folder (a folder is a stage; see docs/design.md).
function(tress_folder_library name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${folder}/*.cpp)
  list(FILTER sources EXCLUDE REGEX "/main\\.cpp$")
  add_library(${name} STATIC ${sources})
endfunction()
