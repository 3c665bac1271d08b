# scoe_base: what every other library uses: random streams, FNV-1a and
# SHA-256 names (libcrypto, from Debian's libssl-dev, which gRPC already
# depends on), the one file-IO module, textproto and binary proto files, the
# one log format, strict number parsing and printing, the clock parts wait on.
find_package(OpenSSL REQUIRED)
add_library(scoe_base clock.cc content_hash.cc file_io.cc log.cc text_proto.cc)
target_link_libraries(scoe_base PUBLIC protobuf::libprotobuf absl::status
  absl::statusor absl::strings absl::str_format absl::synchronization absl::time
  OpenSSL::Crypto)
