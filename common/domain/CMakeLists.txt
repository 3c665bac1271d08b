# scoe_domain: the smart factory, its layouts and scenarios, the exact
# solver and rendering.
file(READ ${CMAKE_SOURCE_DIR}/layouts/default.textproto SCOE_DEFAULT_LAYOUT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_SOURCE_DIR}/layouts/default.textproto)
configure_file(default_layout.cc.in ${CMAKE_BINARY_DIR}/common/domain/default_layout.cc @ONLY)

add_library(scoe_domain
  layout.cc
  scenario.cc
  scenario_index.cc
  scenario_index_cache.cc
  smart_factory.cc
  render.cc
  solver.cc
  ${CMAKE_BINARY_DIR}/common/domain/default_layout.cc)
target_link_libraries(scoe_domain PUBLIC scoe_proto absl::status absl::statusor
  absl::strings absl::str_format absl::span absl::flat_hash_map absl::raw_logging_internal absl::synchronization
  scoe_base)
