// ASCII pictures of a factory state, for the CLI and the docs.
#ifndef SCOE_COMMON_DOMAIN_RENDER_H_
#define SCOE_COMMON_DOMAIN_RENDER_H_

#include <string>

#include "common/domain/smart_factory.h"

namespace scoe {

// The grid ('@' agent, '#' obstacle, a workstation's type letter, '.' free)
// with row/column numbers, then one line per workstation with the items
// sitting there and their remaining steps, and what the agent carries.
std::string Render(const Factory& factory, const FactoryState& state);

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_RENDER_H_
