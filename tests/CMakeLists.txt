# One GoogleTest binary per source folder (tests/<folder>/*_test.cpp), each test case a ctest test.
include(GoogleTest)

file(GLOB support_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
# Shared test harnesses (chi-square, quadrature, image statistics).
if(support_sources)
  add_library(tress_test_support STATIC ${support_sources})
  target_link_libraries(tress_test_support PUBLIC tress_util GTest::gtest)
  set(support_scope PUBLIC)
else()
  add_library(tress_test_support INTERFACE)
  target_link_libraries(tress_test_support INTERFACE tress_util GTest::gtest)
  set(support_scope INTERFACE)
endif()
target_include_directories(tress_test_support ${support_scope} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(tress_test_support ${support_scope}
  TRESS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}" TRESS_SCENES="${PROJECT_SOURCE_DIR}/scenes"
  TRESS_BINARY="$<TARGET_FILE:tress>")

# tests/<folder> links only the library it tests, so each stage's tests build on their own.
function(tress_test_folder folder library)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  set(target tress_test_${folder})
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE ${library} tress_test_support GTest::gtest_main)
  if(library STREQUAL "tress_reyes")
    add_dependencies(${target} tress)
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS ${folder} TIMEOUT 900)
endfunction()

tress_test_folder(util tress_util)
tress_test_folder(rib tress_rib)
tress_test_folder(lights tress_lights)
tress_test_folder(shading tress_shading)
tress_test_folder(reyes tress_reyes)
tress_test_folder(integration tress_reyes)

if(TRESS_BUILD_BENCHMARKS)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cpp)
  foreach(src ${bench_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE tress_reyes benchmark::benchmark)
  endforeach()
endif()
