# Module actors/monitor (layer 8, applications; README.md): foresight-monitor, its Prometheus
# exposition and its page. The exposition and the page's JSON are libraries (layer 1: they read
# only the IDL types) so that unit tests use them without HTTP; cpp-httplib (Debian
# libcpp-httplib-dev) is included by monitor_main.cpp only.
add_library(foresight_prometheus src/prometheus.cpp)
target_include_directories(foresight_prometheus PUBLIC include)
target_link_libraries(foresight_prometheus PUBLIC foresight_idl)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
# the page (issue 26): page.html embedded in the binary, so that the monitor serves it from anywhere
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/page.html FORESIGHT_MONITOR_PAGE)
configure_file(src/page_html.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/page_html.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/page.html)
add_library(foresight_monitor_web src/web.cpp ${CMAKE_CURRENT_BINARY_DIR}/page_html.cpp)
target_include_directories(foresight_monitor_web PUBLIC include)
target_link_libraries(foresight_monitor_web PUBLIC foresight_prometheus foresight_idl foresight_common)
add_executable(foresight-monitor src/monitor_main.cpp)
target_link_libraries(foresight-monitor PRIVATE foresight_monitor_web foresight_dds foresight_idl PkgConfig::HTTPLIB Threads::Threads)
set_target_properties(foresight-monitor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/actors)
