# poolcap_segment: scaled decode, background models, mask clean-up, mask encoding.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video bgsegm)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# libjpeg's own API (same libjpeg-turbo): raw planes without the components the channel ignores
pkg_check_modules(LIBJPEG REQUIRED IMPORTED_TARGET libjpeg)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(Threads REQUIRED)

add_library(poolcap_segment
  src/config.cpp
  src/maskcodec.cpp
  src/decode.cpp
  src/model.cpp
  src/mog2_simd.cpp
  src/cnt_simd.cpp
  src/striped_model.cpp
  src/cleanup.cpp
  src/surface.cpp
  src/pipeline.cpp
)
target_include_directories(poolcap_segment PUBLIC include PRIVATE src)
target_link_libraries(poolcap_segment
  PUBLIC ${OpenCV_LIBS}
  PRIVATE PkgConfig::TURBOJPEG PkgConfig::LIBJPEG PkgConfig::ZSTD Threads::Threads)

add_executable(poolcap_segment_tests
  tests/test_maskcodec.cpp
  tests/test_reorder.cpp
  tests/test_decode.cpp
  tests/test_cleanup.cpp
  tests/test_pipeline.cpp
  tests/test_model.cpp
  tests/test_mog2_simd.cpp
  tests/test_cnt_simd.cpp
)
target_include_directories(poolcap_segment_tests PRIVATE src)
target_link_libraries(poolcap_segment_tests PRIVATE poolcap_segment PkgConfig::TURBOJPEG
  GTest::gtest_main Threads::Threads)
target_compile_definitions(poolcap_segment_tests PRIVATE
  POOLCAP_SOURCE_ROOT="${POOLCAP_SOURCE_ROOT}")
gtest_discover_tests(poolcap_segment_tests DISCOVERY_TIMEOUT 30)

# The capture benchmark's harness (make bench-capture; see bench/README.md).
if(TARGET poolcap_v4l2rec)
  add_executable(poolcap-segbench bench/segbench.cpp)
  target_link_libraries(poolcap-segbench PRIVATE poolcap_segment poolcap_v4l2rec PkgConfig::TURBOJPEG
    Threads::Threads)
  target_include_directories(poolcap-segbench PRIVATE src)  # FrameDecoder for the needed-planes floor
endif()
