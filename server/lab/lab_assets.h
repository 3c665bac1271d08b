// The Lab's static files (server/lab/assets/ and Debian's Chart.js), built
// into the binary by server/lab/embed.cmake, so that the server needs no file
// and no network to serve its pages.
#ifndef SCOE_SERVER_LAB_LAB_ASSETS_H_
#define SCOE_SERVER_LAB_LAB_ASSETS_H_

#include <cstddef>
#include <string_view>

namespace scoe::lab {

struct LabAsset {
  const char* name;  // e.g. "lab.js": served as /assets/lab.js
  const char* type;  // its Content-Type
  const unsigned char* data;
  size_t size;
};

// The asset called `name`, or nullptr.
const LabAsset* FindLabAsset(std::string_view name);

}  // namespace scoe::lab

#endif  // SCOE_SERVER_LAB_LAB_ASSETS_H_
