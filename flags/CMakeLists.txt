# scoe_flags: the strict numeric command-line flags of the three binaries
# (CLI11; header-only). Only binaries use it; nothing in common/ does.
add_library(scoe_flags INTERFACE)
target_link_libraries(scoe_flags INTERFACE scoe_base CLI11::CLI11)
