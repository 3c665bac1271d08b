// Pictures of a factory state: ASCII for the CLI and the docs, SVG for the
// Lab (server/lab/) and `scoe render --svg`. Both follow the same rules.
#ifndef SCOE_COMMON_DOMAIN_RENDER_H_
#define SCOE_COMMON_DOMAIN_RENDER_H_

#include <string>

#include "common/domain/smart_factory.h"

namespace scoe {

// The grid ('@' agent, '#' obstacle, a workstation's type letter, '.' free)
// with row/column numbers, then one line per workstation with the items
// sitting there and their remaining steps, and what the agent carries.
std::string Render(const Factory& factory, const FactoryState& state);

// The same grid as SVG, `cell_px` pixels a cell (1..200): one
// <rect class="cell KIND" data-x=".." data-y=".."> per cell, row by row, where
// KIND is the character Render draws there: "ws" (a workstation, its type
// letter in a <text class="ws-label">), "obstacle", "agent" (the agent's
// cell, with a <circle class="agent-mark">) or "free"; the root <svg> carries
// data-rows and data-cols. Colours are presentation attributes (no style
// attributes), so a page with Content-Security-Policy default-src 'self' can
// show it inline.
std::string RenderSvg(const Factory& factory, const FactoryState& state,
                      int cell_px = 24);

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_RENDER_H_
