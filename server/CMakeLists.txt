# scoe-server: jobs, queue/leases, model store, checkpoints, metrics, the gRPC
# services, and the Lab (lab/: the read-only web view, --http-listen).
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(civetweb CONFIG REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/hub_sources.cmake)
add_library(scoe_server_lib ${SCOE_HUB_SOURCES} rpc_server.cc services.cc)
target_link_libraries(scoe_server_lib PUBLIC scoe_experiment scoe_interop scoe_rpc absl::synchronization
  prometheus-cpp::core gRPC::grpc++_reflection)

# The Lab's assets, built into the binary (lab/embed.cmake): its own files and
# Debian's Chart.js (libjs-chart.js), so the pages need no file and no CDN.
find_file(SCOE_CHART_JS chart.min.js PATHS /usr/share/javascript/chart.js
  NO_DEFAULT_PATH)
if(NOT SCOE_CHART_JS)
  message(FATAL_ERROR "chart.min.js not found: install libjs-chart.js "
    "(scripts/install-deps.sh)")
endif()
set(LAB_DIR ${CMAKE_CURRENT_SOURCE_DIR}/lab/assets)
set(LAB_ASSETS
  "lab.html=text/html=${LAB_DIR}/lab.html"
  "login.html=text/html=${LAB_DIR}/login.html"
  "lab.css=text/css=${LAB_DIR}/lab.css"
  "lab.js=application/javascript=${LAB_DIR}/lab.js"
  "chart.js=application/javascript=${SCOE_CHART_JS}")
set(LAB_ASSET_FILES ${LAB_DIR}/lab.html ${LAB_DIR}/login.html ${LAB_DIR}/lab.css
  ${LAB_DIR}/lab.js ${SCOE_CHART_JS})
# One command-line argument: entries separated by '|', not ';'.
string(REPLACE ";" "|" LAB_ASSETS_ARG "${LAB_ASSETS}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/lab_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/lab_assets.cc
    "-DASSETS=${LAB_ASSETS_ARG}" -P ${CMAKE_CURRENT_SOURCE_DIR}/lab/embed.cmake
  DEPENDS ${LAB_ASSET_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/lab/embed.cmake
  COMMENT "Embedding the Lab's assets" VERBATIM)
add_library(scoe_lab lab/lab_api.cc lab/lab_server.cc lab/lab_views.cc
  ${CMAKE_CURRENT_BINARY_DIR}/lab_assets.cc)
target_link_libraries(scoe_lab PUBLIC scoe_server_lib civetweb::civetweb)

add_executable(scoe-server server_main.cc)
target_link_libraries(scoe-server PRIVATE scoe_server_lib scoe_lab prometheus-cpp::pull
  scoe_flags Threads::Threads)
